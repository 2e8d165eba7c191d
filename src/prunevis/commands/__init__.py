"""One module per ``prunevis`` verb (see ``prunevis.cli``)."""
