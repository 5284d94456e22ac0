"""sphfoam's built-in plugins (installed as ``sphfoam_plugins``).

Every paper variant is a choice of these plugins. Each sub-package registers its
types through the ``sphfoam`` entry-point group declared in ``pyproject.toml``,
exactly as a third-party package would: they are the living example.
"""
