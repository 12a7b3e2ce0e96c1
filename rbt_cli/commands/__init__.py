"""CLI commands. Each module exposes ``register(app)``; commands parse, call the library, render, exit."""
