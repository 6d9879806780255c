"""Sub-commands of the ``atl`` command line, one module each."""
