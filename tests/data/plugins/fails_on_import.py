"""A task plugin that cannot be imported: it raises on its third statement (tests/test_plugins.py)."""

LIMIT = 1.0
raise RuntimeError("the plugin's own error")
