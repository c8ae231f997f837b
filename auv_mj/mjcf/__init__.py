"""MJCF generation for the auv_mj vehicle (``build.py``) and its element names (``names.py``)."""
