"""The package's version, in one place: pyproject.toml reads it, `monopod --version` prints
it, and CHANGELOG.md lists what changed in each."""

__version__ = "0.2.0.dev0"
