"""The desktop app and the command line. Thin: it asks relief_core to draw."""
