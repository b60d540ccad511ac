"""Command-line edge of exostab."""
