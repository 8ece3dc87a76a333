"""Machine constants of the roller (drum, frame, mounts) — DD138 defaults from the paper.

Units: kg, N/m, m, kg*m^2. The mount damping is hysteretic: cdf = kdf * eta / Omega
(loss factor eta), so it depends on the excitation circular frequency Omega.
Drum length and radius are not in the paper (a documented choice: a DD138-class 84" drum,
L = 2.13 m, R = 0.76 m).
"""
from __future__ import annotations

from dataclasses import dataclass

from ..params import param, record_from_params, record_params, validate_record

G = 9.81  # m/s^2, as in the paper

#: the DD138's two eccentric moment settings m0e0 (kg*m, paper): the default everywhere is the low one
ECCENTRIC_MOMENT_LOW, ECCENTRIC_MOMENT_HIGH = 0.98, 2.32

_POS = dict(min=0.0, min_exclusive=True)


@dataclass(frozen=True)
class MachineParams:
    """Roller constants. Defaults: Ingersoll Rand DD138 (van Susante & Mooney 2008)."""

    drum_mass: float = param(2638.0, "drum mass md, eccentric included", "kg", **_POS)
    frame_mass: float = param(4565.0, "frame mass mf carried by this drum", "kg", **_POS)
    mount_stiffness: float = param(3.4e6, "drum-frame rubber mount stiffness kdf", "N/m", **_POS)
    mount_loss_factor: float = param(0.16, "mount loss factor eta (cdf = kdf*eta/Omega)", "",
                                     min=0.0, max=2.0)
    drum_length: float = param(2.13, "drum length L", "m", max=5.0, **_POS)
    drum_radius: float = param(0.76, "drum radius R", "m", max=2.0, **_POS)
    drum_roll_inertia: float = param(400.0, "drum roll inertia Ixx_d about the travel axis",
                                     "kg*m^2", **_POS)
    frame_roll_inertia: float = param(600.0, "frame roll inertia Ixx_f about the travel axis",
                                      "kg*m^2", **_POS)
    gravity: float = param(G, "gravitational acceleration", "m/s^2", max=20.0, **_POS)

    def __post_init__(self):
        # validated through the same specs a parameter file uses (clear error naming the bound)
        validate_record(self, "MachineParams")

    @classmethod
    def from_params(cls, values: dict, prefix: str = "") -> "MachineParams":
        """Build from a flat parameter dict (keys ``prefix + name``); unknown keys are rejected."""
        mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
        return record_from_params(cls, mine, source="machine parameters")

    @property
    def static_weight(self) -> float:
        """(md + mf) g in N: the static load on the soil under this drum."""
        return (self.drum_mass + self.frame_mass) * self.gravity

    def mount_damping(self, omega: float) -> float:
        """cdf = kdf * eta / Omega in N*s/m (Omega in rad/s, > 0)."""
        return self.mount_stiffness * self.mount_loss_factor / omega


MACHINE_PARAMS = record_params(MachineParams)
DD138 = MachineParams()
