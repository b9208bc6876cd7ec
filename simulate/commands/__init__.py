"""The ``simulate`` command line."""
