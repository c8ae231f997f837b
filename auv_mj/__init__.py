"""auv_mj: MuJoCo testbed for a vectored-ducted-thruster AUV."""

__version__ = "0.1.0"
