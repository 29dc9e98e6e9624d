"""The four objectives G1..G4 and the per-AGV quantities they are made of.

G1 = total running time, G2 = maximum running time, G3 = total energy, G4 = maximum energy; all
minimised. Energies are in J, times in s.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from matec.errors import MatecInputError

OBJECTIVE_NAMES = ("G1", "G2", "G3", "G4")


@dataclass(frozen=True)
class Objectives:
    """One point in objective space."""

    G1: float
    G2: float
    G3: float
    G4: float

    @classmethod
    def from_agvs(cls, times: Sequence[float], energies: Sequence[float]) -> Objectives:
        """Aggregate per-AGV running times and energies (empty fleets give zeros)."""
        return cls(
            G1=sum(times),
            G2=max(times, default=0),
            G3=sum(energies),
            G4=max(energies, default=0),
        )

    @classmethod
    def from_dict(cls, data: dict[str, float]) -> Objectives:
        """Read ``{"G1": .., "G2": .., "G3": .., "G4": ..}``."""
        return cls(*(data[name] for name in OBJECTIVE_NAMES))

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(G1, G2, G3, G4)``."""
        return (self.G1, self.G2, self.G3, self.G4)

    def as_dict(self) -> dict[str, float]:
        """``{"G1": .., ...}``."""
        return dict(zip(OBJECTIVE_NAMES, self.as_tuple(), strict=True))

    def weakly_dominates(self, other: Objectives) -> bool:
        """True when no objective is worse than ``other``'s."""
        return all(a <= b for a, b in zip(self.as_tuple(), other.as_tuple(), strict=True))

    def dominates(self, other: Objectives) -> bool:
        """True when no objective is worse and at least one is better."""
        return self.weakly_dominates(other) and self.as_tuple() != other.as_tuple()


def energy_of_seconds(
    loaded_seconds: float, unloaded_seconds: float, loaded_rate: float, unloaded_rate: float
) -> float:
    """Energy of a timeline under the ``per_second`` model."""
    return loaded_rate * loaded_seconds + unloaded_rate * unloaded_seconds


#: Largest weight of a weighted objective: larger ones make the MILP's coefficients meaningless.
MAX_WEIGHT = 1e6


def normalise_weights(
    weights: Mapping[str, float] | None, objective: str | None = None
) -> dict[str, float]:
    """Weights on all of G1..G4 from a partial mapping, or a unit weight on one objective.

    ``None`` weights select ``objective`` (default G1). Weights must be >= 0, not all zero, and
    name only G1..G4.
    """
    if weights is None:
        objective = objective or "G1"
        if objective not in OBJECTIVE_NAMES:
            raise MatecInputError(
                "objective", f"must be one of {list(OBJECTIVE_NAMES)}, got {objective!r}"
            )
        return {name: float(name == objective) for name in OBJECTIVE_NAMES}
    unknown = set(weights) - set(OBJECTIVE_NAMES)
    if unknown:
        raise MatecInputError("weights", f"unknown objective(s) {sorted(unknown)}")
    out = {name: float(weights.get(name, 0.0)) for name in OBJECTIVE_NAMES}
    for name, w in out.items():
        if not 0 <= w <= MAX_WEIGHT:  # also rejects NaN
            raise MatecInputError(
                "weights", f"{name}={w:g}: a weight is a finite number between 0 and {MAX_WEIGHT:g}"
            )
    if not any(out.values()):
        raise MatecInputError("weights", "weights must be >= 0 and not all zero")
    return out


def parse_weights(text: str) -> dict[str, float]:
    """``"G1=1,G3=0.001"`` (the CLI's ``--weights``) -> weights on all of G1..G4."""
    weights: dict[str, float] = {}
    for part in text.split(","):
        name, sep, value = part.partition("=")
        if name.strip() in weights:  # G1=1,G1=2 used to keep the last one silently
            raise MatecInputError("--weights", f"{name.strip()} is given twice in {text!r}")
        try:
            weights[name.strip()] = float(value)
        except ValueError:
            raise MatecInputError("--weights", f"{part!r} is not NAME=NUMBER") from None
        if not sep:
            raise MatecInputError("--weights", f"{part!r} is not NAME=NUMBER")
    return normalise_weights(weights)
