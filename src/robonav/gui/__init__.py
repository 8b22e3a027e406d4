"""The browser GUI (``robonav gui``), built on viser.

Core code never imports this package; viser itself is imported only when the app starts
(``robonav.gui.app.RoboNavGui.start``), so ``robonav.gui.geometry``, ``robonav.gui.panels`` and
``robonav.gui.episode`` work without the GUI extra.
"""
