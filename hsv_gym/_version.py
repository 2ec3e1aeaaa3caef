"""The package version (its own module, so that code below the envs can read it without
importing the package root, which registers the Gymnasium ids)."""

__version__ = "0.1.0"
