"""Route modules, one per resource; backend/api/__init__.py mounts them under /api."""
