"""The insertion methods, by their public name (``evaluate --controller``, ``insert --controller``).

=========== ============================================================================
name        method
=========== ============================================================================
``lfd``     the DMP alone (:class:`~insertkit.control.insertion.plans.LfdPlan`)
``lfd+sl``  the DMP and the learned correction (:class:`~insertkit.control.insertion.plans.CorrectivePlan`)
``spiral``  spiral search about the estimate (:func:`~insertkit.control.insertion.spiral_search.spiral_search`)
=========== ============================================================================

This module is light (the methods load their phases when first run), so the command line derives
its choices and help from :data:`METHODS` without loading the controllers. Adding a method: a
function with the ``run`` signature of :class:`InsertionMethod` and one ``METHODS.add`` here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from insertkit.registry import Registry

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from insertkit.config import Config
    from insertkit.control.insertion.interfaces import MisalignmentPredictor, Skill
    from insertkit.control.insertion.result import InsertionResult
    from insertkit.robot import Robot

__all__ = ["INSERTION_CONTROLLERS", "METHODS", "InsertionMethod", "insertion_method"]

InsertFn = Callable[["Robot", "Config", "NDArray[np.float64]", "Skill | None", "MisalignmentPredictor | None"], "InsertionResult"]


@dataclass(frozen=True)
class InsertionMethod:
    """A trial-level insertion method ("lfd", "lfd+sl", "spiral"): how one trial inserts the peg.

    Attributes:
        needs_model: it reads the learned misalignment model (the caller must give one).
        run: ``run(robot, config, goal_estimate (3,) m, skill, model) -> InsertionResult``.
    """

    needs_model: bool
    run: InsertFn


def _lfd(
    robot: Robot, config: Config, goal: NDArray[np.float64], skill: Skill | None, model: MisalignmentPredictor | None
) -> InsertionResult:
    from insertkit.control.insertion.loop import insert

    del model  # LfD alone never reads the model
    return insert(robot, config, goal_estimate=goal, skill=skill, controller="lfd")


def _lfd_sl(
    robot: Robot, config: Config, goal: NDArray[np.float64], skill: Skill | None, model: MisalignmentPredictor | None
) -> InsertionResult:
    from insertkit.control.insertion.loop import insert

    return insert(robot, config, goal_estimate=goal, skill=skill, model=model, controller="lfd+sl")


def _spiral(
    robot: Robot, config: Config, goal: NDArray[np.float64], skill: Skill | None, model: MisalignmentPredictor | None
) -> InsertionResult:
    from insertkit.control.insertion.spiral_search import spiral_search

    return spiral_search(robot, config, goal, skill, model)


#: name -> method. Names are public (the command line's ``--controller``): add, never rename.
METHODS: Registry[InsertionMethod] = Registry("insertion controller")
METHODS.add("lfd", InsertionMethod(needs_model=False, run=_lfd), "DMP alone")
METHODS.add("lfd+sl", InsertionMethod(needs_model=True, run=_lfd_sl), "with the learned correction")
METHODS.add("spiral", InsertionMethod(needs_model=False, run=_spiral), "spiral search")

#: the public name of :data:`METHODS` (the command line calls a method its ``--controller``)
INSERTION_CONTROLLERS = METHODS


def insertion_method(name: str) -> InsertionMethod:
    """The registered :class:`InsertionMethod` called ``name``.

    Raises:
        ConfigError: ``name`` is not registered (the message lists the allowed names).
    """
    return METHODS[name]
