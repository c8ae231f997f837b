"""The option tables of ``[controller.gains]``, ``[controller.servo]`` and
``[controller.trim_gains]``: default, type, range, unit and doc of every key.

The loader (:mod:`auv_mj.run.loader`) validates against them, the schema reference
lists them, and the loop (:mod:`auv_mj.run.loop`) resolves them into the drive's and
the trim's gains.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from auv_mj.control.commands import DUCT_SPIN_LIMIT_RPM
from auv_mj.control.drive import JOINT_PD_BANDWIDTH_HZ
from auv_mj.control.servo import ServoGains
from auv_mj.control.trim import TrimGains


@dataclass(frozen=True)
class GainSpec:
    """One entry of ``[controller.gains]``: default and allowed range (lo exclusive)."""

    default: float
    lo: float
    hi: float
    unit: str
    doc: str


@dataclass(frozen=True)
class OptionSpec:
    """One entry of ``[controller.servo]`` or ``[controller.trim_gains]``.

    Attributes:
        default: the value when the file leaves it out; None for a number taken from
            the vehicle (``vehicle_key`` of ``[servo]``).
        type: ``"number"`` (in [lo, hi], lo exclusive when ``lo_open``), ``"choice"``
            (one of ``choices``) or ``"bool"``.
        unit, doc: for the schema reference.
    """

    default: Any
    type: str
    doc: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    choices: tuple[str, ...] = ()
    vehicle_key: str | None = None


DRIVE_KINDS = ("servo", "ideal")
"""``controller.kind``: ``"servo"`` (the paper's servo, :mod:`auv_mj.control.servo`) or
``"ideal"`` (the stiff stand-in joint PD of :class:`auv_mj.control.drive.JointPD`)."""


_G = ServoGains.__dataclass_fields__


_T = TrimGains.__dataclass_fields__


def _num(name, doc, unit, lo, hi, *, lo_open=False, fields=_G, **kw) -> OptionSpec:
    return OptionSpec(default=kw.pop("default", fields[name].default), type="number",
                      doc=doc, unit=unit, lo=lo, hi=hi, lo_open=lo_open, **kw)


DRIVE_GAINS: dict[str, GainSpec] = {
    "wrist_bandwidth_hz": GainSpec(
        default=JOINT_PD_BANDWIDTH_HZ, lo=0.0, hi=200.0, unit="Hz",
        doc="natural frequency of the stand-in joint PD (critically damped;"
            " kind = \"ideal\")",
    ),
}

SERVO_OPTIONS: dict[str, OptionSpec] = {
    "amplifier_gain": _num(
        "amplifier_gain", "K_a, V per rad of feedback error; 0.2 with motor-shaft"
        " feedback is S2 (20 V/rad at the joint), 0.805 is S4 (80.5 V/rad)", "V/rad",
        0.0, 100.0, lo_open=True, default=None, vehicle_key="amplifier_gain"),
    "feedback": OptionSpec(
        "motor", "choice", "error on the motor-shaft angle (S2) or the paper's"
        " literal joint angle (S1, 100x slower)", choices=("motor", "joint")),
    "discretization": OptionSpec(
        "tustin", "choice", "discretization of the lead corrector",
        choices=("tustin", "zoh")),
    "velocity_feedforward": _num(
        "velocity_feedforward", "fraction of the back-EMF and viscous voltage fed"
        " forward from the set-point rate (0: the paper's pure error loop)", "-",
        0.0, 2.0),
    "acceleration_feedforward": _num(
        "acceleration_feedforward", "fraction of the inertia current fed forward"
        " from the set-point acceleration", "-", 0.0, 2.0),
    "inductance_feedforward": _num(
        "inductance_feedforward", "fraction of L di/dt of the feed-forward current",
        "-", 0.0, 2.0),
    "load_feedforward": OptionSpec(
        True, "bool", "feed forward the wrist's static loads (weight of the links,"
        " platform, duct and screw less the buoyancy of what they displace; the duct's"
        " side force, drag and water torque)"
        " carried to the joints by -J^T: the paper's S_m compensation of Q_c"),
    "friction_compensation": _num(
        "friction_compensation", "c_f, fraction of the Coulomb friction compensated"
        " (paper 5.2: 0.8)", "-", 0.0, 2.0),
    "friction_source": OptionSpec(
        "reference", "choice", "direction of the friction compensation: the"
        " set-point rate or the measured rate", choices=("reference", "measured")),
    "friction_velocity": _num(
        "friction_velocity", "width of the compensation's smooth sign (motor shaft)",
        "rad/s", 0.0, 1000.0, lo_open=True),
    "integral_time": _num(
        "integral_time", "T_i of an integral action (0: none, as the paper)", "s",
        0.0, 100.0),
    "tracking_time": _num(
        "tracking_time", "T_t of the integral's back-calculation anti-windup"
        " (0: sqrt(T_i (T1 - T2)))", "s", 0.0, 100.0),
    "anti_windup": OptionSpec(True, "bool", "back-calculation anti-windup of the"
                              " integral"),
}

TRIM_OPTIONS: dict[str, OptionSpec] = {
    "kp": _num("kp", "roll-angle gain, as a roll torque demand", "N m/rad", 0.0, 1e4,
               fields=_T),
    "ki": _num("ki", "roll integral gain", "N m/(rad s)", 0.0, 1e4, fields=_T),
    "kd": _num("kd", "roll-rate gain", "N m s/rad", 0.0, 1e4, fields=_T),
    "feedforward": OptionSpec(True, "bool", "the duct-torque model's spin that"
                              " cancels the screw torque (eq. 5.1's n term)"),
    "max_spin_rpm": _num("max_spin_rpm", "limit of the trim's duct spin", "rpm", 0.0,
                         DUCT_SPIN_LIMIT_RPM, lo_open=True, fields=_T),
    "max_accel_rpm_s": _num("max_accel_rpm_s", "limit of the rate of change of the"
                            " trim's duct spin", "rpm/s", 0.0, 1e4, lo_open=True,
                            fields=_T),
    "bandwidth": _num("bandwidth", "natural frequency of the trim's critically damped"
                      " output filter", "rad/s", 0.0, 1e3, lo_open=True, fields=_T),
    "min_flow": _num("min_flow", "floor on the duct's axial flow in the feedback's"
                     " torque sensitivity", "m/s", 0.0, 10.0, lo_open=True, fields=_T),
    "ff_range_rpm": _num("ff_range_rpm", "search range of the feed-forward's"
                         " torque balance", "rpm", 0.0, DUCT_SPIN_LIMIT_RPM, lo_open=True,
                         fields=_T),
    "yield_to_steering": OptionSpec(True, "bool", "the trim slows its spin down"
                                    " while the servos cannot follow the steering"),
    "yield_current": _num("yield_current", "wrist motor current, as a fraction of"
                          " the limit, above which the trim yields", "-", 0.0, 1.0,
                          lo_open=True, fields=_T),
    "max_lead_deg": _num("max_lead_deg", "anti-windup: the most the commanded duct"
                         " spin angle may lead the measured one", "deg", 0.0, 180.0,
                         lo_open=True, fields=_T),
}


def servo_options(params, servo: dict[str, Any]) -> dict[str, Any]:
    """Every :data:`SERVO_OPTIONS` entry, the vehicle's values for the unset ones."""
    out = {}
    for name, spec in SERVO_OPTIONS.items():
        if name in servo:
            out[name] = servo[name]
        elif spec.vehicle_key:
            out[name] = getattr(params.servo, spec.vehicle_key)
        else:
            out[name] = spec.default
    return out

def check_gains(gains: dict[str, float], rate_hz: float) -> tuple[str, str] | None:
    """Cross-checks of the gains against the control rate: (key, message) or None."""
    bw = gains["wrist_bandwidth_hz"]
    if bw > rate_hz / 20.0:
        return (
            "wrist_bandwidth_hz",
            f"= {bw:g}: expected at most controller.rate_hz / 20 = {rate_hz / 20:g}"
            " (the PD is sampled at the control rate)",
        )
    return None
