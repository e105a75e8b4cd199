"""neurodob: a MuJoCo testbed for vehicle lateral control and the NeuroDOB reference implementation."""

__version__ = "0.1.0"
