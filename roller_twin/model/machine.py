"""Machine constants of the roller (drum, frame, mounts) — DD138 defaults from the paper.

Units: kg, N/m, m, kg*m^2. The mount damping is hysteretic: cdf = kdf * eta / Omega
(loss factor eta), so it depends on the excitation circular frequency Omega.
Drum length and radius are not in the paper (a documented choice: a DD138-class 84" drum,
L = 2.13 m, R = 0.76 m).
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from ..params import Param, validate

G = 9.81  # m/s^2, as in the paper

MACHINE_PARAMS = (
    Param("drum_mass", 2638.0, "drum mass md, eccentric included", "kg", min=0.0, min_exclusive=True),
    Param("frame_mass", 4565.0, "frame mass mf carried by this drum", "kg", min=0.0, min_exclusive=True),
    Param("mount_stiffness", 3.4e6, "drum-frame rubber mount stiffness kdf", "N/m", min=0.0,
          min_exclusive=True),
    Param("mount_loss_factor", 0.16, "mount loss factor eta (cdf = kdf*eta/Omega)", "", min=0.0, max=2.0),
    Param("drum_length", 2.13, "drum length L", "m", min=0.0, min_exclusive=True, max=5.0),
    Param("drum_radius", 0.76, "drum radius R", "m", min=0.0, min_exclusive=True, max=2.0),
    Param("drum_roll_inertia", 400.0, "drum roll inertia Ixx_d about the travel axis", "kg*m^2",
          min=0.0, min_exclusive=True),
    Param("frame_roll_inertia", 600.0, "frame roll inertia Ixx_f about the travel axis", "kg*m^2",
          min=0.0, min_exclusive=True),
    Param("gravity", G, "gravitational acceleration", "m/s^2", min=0.0, min_exclusive=True, max=20.0),
)


@dataclass(frozen=True)
class MachineParams:
    """Roller constants. Defaults: Ingersoll Rand DD138 (van Susante & Mooney 2008)."""

    drum_mass: float = 2638.0
    frame_mass: float = 4565.0
    mount_stiffness: float = 3.4e6
    mount_loss_factor: float = 0.16
    drum_length: float = 2.13
    drum_radius: float = 0.76
    drum_roll_inertia: float = 400.0
    frame_roll_inertia: float = 600.0
    gravity: float = G

    def __post_init__(self):
        # validate through the same specs a parameter file uses (clear error naming the bound)
        validate(MACHINE_PARAMS, {f.name: getattr(self, f.name) for f in fields(self)},
                 source="MachineParams")

    @classmethod
    def from_params(cls, values: dict, prefix: str = "") -> "MachineParams":
        """Build from a flat parameter dict (keys ``prefix + name``); unknown keys are rejected."""
        mine = {k[len(prefix):]: v for k, v in values.items() if k.startswith(prefix)}
        return cls(**validate(MACHINE_PARAMS, mine, source="machine parameters"))

    @property
    def static_weight(self) -> float:
        """(md + mf) g in N: the static load on the soil under this drum."""
        return (self.drum_mass + self.frame_mass) * self.gravity

    def mount_damping(self, omega: float) -> float:
        """cdf = kdf * eta / Omega in N*s/m (Omega in rad/s, > 0)."""
        return self.mount_stiffness * self.mount_loss_factor / omega


DD138 = MachineParams()
