"""One contact with compliant ground: the terrain point, its current impact instance and
the phase, with the instance transitions of Table 1 (shared by the Detailed Model and the
drops)."""
from __future__ import annotations

from dataclasses import dataclass

from monopod.terrain import ImpactInstance, TerrainMemory, TerrainPoint


@dataclass
class ContactPhase:
    """The terrain point, its impact instance i (Eqs. (18)-(19)) and the phase,
    'compression' (λ_c on y_e^{i−1}) or 'restitution' (λ_r on y_e^i)."""

    point: TerrainPoint
    inst: ImpactInstance
    phase: str = "compression"

    @property
    def lam(self) -> float:
        """λ of Eq. (18) in the current phase."""
        return self.inst.coefficients(self.phase)[0]

    @property
    def y_e(self) -> float:
        """Residual depth y_e (m) the force of Eq. (18) acts beyond, in the current phase."""
        return self.inst.coefficients(self.phase)[1]

    def max_compression(self, memory: TerrainMemory, y_cmax: float) -> dict:
        """Maximum compression at penetration y_cmax (m), ẏ_g = 0 (Table 1, step 3):
        λ_r^i by (20), y_e^i by (22); the phase turns to restitution.

        Returns
        -------
        dict
            The event's info: i, y_cmax (m), y_e (m), lambda_c, lambda_r.
        """
        memory.max_compression(self.point, self.inst, y_cmax)
        self.phase = "restitution"
        return {"i": self.inst.i, "y_cmax": y_cmax, "y_e": self.inst.y_e,
                "lambda_c": self.inst.lambda_c, "lambda_r": self.inst.lambda_r}

    def recompression(self, memory: TerrainMemory) -> dict:
        """ẏ_g back to 0 with the force on (Table 1, step 6): instance i+1 with
        λ_c = λ_r^i, in compression.

        Returns
        -------
        dict
            The event's info: i, lambda_c, y_e (m, the depth the new instance starts on).
        """
        self.inst = memory.start_instance(self.point)
        self.phase = "compression"
        return {"i": self.inst.i, "lambda_c": self.inst.lambda_c, "y_e": self.inst.y_e_prev}
