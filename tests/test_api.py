"""insertkit.api: its doctests, run as written on the simulated robot (a few seconds).

The module docstring's session (collect, train, predict, demonstrate, fit a skill) runs
first; the functions' examples then use what it made, as a reader of the module would.
"""

from __future__ import annotations

import doctest
import inspect
import typing

import pytest

import insertkit.api as api


@pytest.mark.slow
def test_the_doctests_run_as_written():
    finder = doctest.DocTestFinder()
    tests = {t.name: t for t in finder.find(api)}
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    session = tests.pop("insertkit.api")
    runner.run(session, clear_globs=False)
    assert runner.failures == 0, "the module's session failed"
    for name in sorted(tests):
        test = tests[name]
        test.globs = dict(session.globs)
        runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0
    assert result.attempted >= 20


def test_every_public_function_is_documented_typed_and_exemplified():
    finder = doctest.DocTestFinder()
    with_examples = {t.name.rsplit(".", 1)[-1] for t in finder.find(api) if t.examples}
    for name in api.__all__:
        fn = getattr(api, name)
        assert inspect.getdoc(fn), name
        hints = typing.get_type_hints(fn, globalns=vars(api) | _type_names())
        assert "return" in hints, name
        assert name in with_examples or name == "load_skill", f"{name} has no example"


def _type_names() -> dict[str, object]:
    from insertkit.demonstration import Demonstration
    from insertkit.evaluation.results import ReproduceResults
    from insertkit.learning.dataset import SteadyData
    from insertkit.learning.models import MisalignmentModel
    from insertkit.learning.prediction import Prediction, TrialPredictions
    from insertkit.skills.dmp import CartesianDMP

    return {"CartesianDMP": CartesianDMP, "Demonstration": Demonstration, "ReproduceResults": ReproduceResults,
            "SteadyData": SteadyData, "MisalignmentModel": MisalignmentModel, "Prediction": Prediction,
            "TrialPredictions": TrialPredictions}


def test_the_api_is_what_the_command_line_does(tmp_path):
    """api.train is `insertkit train`: the same model from the same data (same predictions)."""
    import numpy as np

    from insertkit.cli import main

    data = api.collect(tmp_path / "d.h5", trials=12, seed=4)
    model = api.train(data, tmp_path / "api_model")
    assert main(["train", str(data), "--out", str(tmp_path / "cli_model")]) == 0
    w = api.read(data).wrench[:3]
    np.testing.assert_array_equal(api.predict(model, w).d_mean_m, api.predict(tmp_path / "cli_model", w).d_mean_m)
