"""The fixed eye-to-hand RGB-D camera: pose, intrinsics, rendering and its depth noise model."""
