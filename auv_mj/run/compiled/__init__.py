"""The compiled closed loop: ctypes glue between the Python controllers (the readable
reference, :mod:`auv_mj.control`) and their C twins in ``auv_mj/control/_c``, built
into the native library of :mod:`auv_mj.plant.native`.

One module per C unit packs a Python controller's settings into the flat
configuration its C twin reads (``planner``, ``servo``, ``trim``, ``channels``);
``loop`` composes them into the control period of :class:`auv_mj.run.loop._Loop`
and runs it between physics steps without entering Python.
"""
