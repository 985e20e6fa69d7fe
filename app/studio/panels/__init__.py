"""One function per panel: each reads the app state and the document and issues commands."""
