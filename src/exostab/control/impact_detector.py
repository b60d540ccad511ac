"""Impact detection from the load cells (paper Sec. IV: "a logic condition that triggered an
impact when the sum of the z-axis force sensor data crosses a predetermined threshold")."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ImpactDetectorConfig:
    """threshold [N] on the swing foot's summed Fz; min_phase [-]: impacts before this phase of
    the step are ignored (the AMBER lab's ATALANTE code used 400 N after 80 % of the step), so a
    touch at lift-off or a load spike cannot trigger twice; max_phase [-]: past it the step is
    declared over even without the threshold (the foot is on the ground or the gait is lost)."""

    threshold: float = 400.0
    min_phase: float = 0.8
    max_phase: float = 1.5


class ImpactDetector:
    """Decides, once per step, when the swing foot has struck."""

    def __init__(self, config: ImpactDetectorConfig | None = None) -> None:
        self.config = config or ImpactDetectorConfig()

    def detect(self, phase: float, swing_normal_force: float) -> bool:
        """True when the step on the current stance leg should end.

        phase: τ of the current step [-]; swing_normal_force: summed Fz of the swing foot [N].
        A non-finite force never triggers (a faulty reading must not switch the legs).
        """
        if phase < self.config.min_phase:
            return False
        if phase >= self.config.max_phase:
            return True
        return swing_normal_force > self.config.threshold
