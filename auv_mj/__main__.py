"""``python -m auv_mj``: the ``auv-mj`` command line."""

from auv_mj.cli import _entry

_entry()
