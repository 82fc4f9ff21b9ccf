"""hmarl's version, apart from the package's face (`hmarl`, the Python API's door, above every layer) so that
any layer may read it."""

__version__ = "0.2.0"
