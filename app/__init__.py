"""slimloc: small location-recognition databases from big image collections and SfM models."""

__version__ = "0.1.0"
