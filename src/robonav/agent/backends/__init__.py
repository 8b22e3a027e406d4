"""Decision backends behind one interface, chosen by name: ``rules`` (offline expert policy, the
default and the fallback), ``openai`` (any OpenAI-compatible endpoint), ``llamacpp`` (a local
GGUF model, grammar-constrained). See :func:`robonav.agent.backends.base.make_backend`."""
