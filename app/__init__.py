"""handbench: a browser workbench for dexterous robotic hands."""

__version__ = "0.1.0"
