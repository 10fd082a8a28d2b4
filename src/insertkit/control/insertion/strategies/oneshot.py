"""One-shot steps: move by the GP's mean when it is sure, the paper's sign steps otherwise.

After a failed attempt with prediction (mean d_hat, std s, P(d > 0)), the step is

    step = -d_hat                    if max_j s_j <= ``insertion.oneshot_max_std_m``, the reading is
                                     familiar to the model (``insertion.familiarity_min``)
                                     and no earlier attempt of this insertion moved by the mean,
    step = the paper's sign step     otherwise (:class:`~insertkit.control.insertion.strategies.sign.SignStep`,
                                     whose state is updated on every attempt),

so a good mean is never thrown away by a confidence gate on P (the regression strategy's
limit), and a miss (the mean moved the peg but it still rests on the plate) falls back to
the paper's loop, which converges where the model is wrong. The step is not clipped below:
a mean of 0.3 mm moves 0.3 mm.

Motion (:meth:`OneShotStep.motion`), with ``insertion.oneshot_motion = "slide"``: the peg, resting on
the plate after the reading, slides to the new aim in contact at ``insertion.slide_speed_m_s``
(control/insertion/slide.py), no retract, lift or free-space move. It is not the default: a slide that meets
an obstacle strikes it like a free-space move at its speed (63 N true at 10 mm/s on the simulated
UR5e; tests/test_slide.py), so its obstacle-safe speed (2 mm/s) is below the guarded hop's 4 mm/s.

By default (``oneshot_motion = "hop"``): the peg retracts only to ``insertion.oneshot_retract_height_m``
above the plate (1 mm clears a flat plate; the lateral move is in free space) and moves at
``insertion.oneshot_move_speed_m_s`` with no hold after the move: in free space the force
limit is not at stake, and the re-approach is the accommodation controller's descent, which
knows the plate height from the previous contact's rest (its touchdown slow zone starts 0.2 mm
above it instead of the 1 mm band, and ends 0.2 mm below it in the bore; control/motion/descent.py);
the lateral move runs under the safety supervisor, so one that meets an unexpected contact
stops on the force limit, with its reason, like every descent.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from insertkit.control.insertion.attempt import AttemptLog
from insertkit.control.insertion.strategies.base import Motion, Prediction
from insertkit.control.insertion.strategies.sign import SignStep

__all__ = ["OneShotStep"]


class OneShotStep(SignStep):
    """The GP mean as one correction when its std is small; sign steps otherwise or after a miss."""

    name = "oneshot"
    summary = "the GP mean once, when sure"

    def reset(self) -> None:
        super().reset()
        self.used_mean = False  # an earlier attempt of this insertion moved by the mean

    def motion(self) -> Motion:
        ic, dc = self.config.insertion, self.config.descent
        speed = ic.oneshot_move_speed_m_s
        slide = ic.slide_speed_m_s if ic.oneshot_motion == "slide" else None
        return Motion(
            min(ic.oneshot_retract_height_m, dc.retract_height_m), speed, speed, 0.0, supervised=True, slide_speed_m_s=slide
        )

    def next_step(self, prediction: Prediction, history: Sequence[AttemptLog]) -> NDArray[np.float64]:
        sign_step = super().next_step(prediction, history)  # keeps the sign rule's state current
        # the mean only for a reading the model knows: off its domain a small std can be confidently wrong
        sure = bool(np.all(prediction.d_std_m <= self.config.insertion.oneshot_max_std_m)) and prediction.familiar(self.config)
        if sure and not self.used_mean:
            self.used_mean = True
            return -np.asarray(prediction.d_mean_m, dtype=float)
        return sign_step
