"""app: the Mien studio, renderer and command line. Imports facecore; facecore never imports this."""

from facecore import __version__

__all__ = ["__version__"]
