"""Replay: prediction, comparison, events, reports, the console, and the ``marmotte`` command."""
