"""The one pipeline (demo -> DMP -> exploration -> GP models), through the shared fixture."""

from __future__ import annotations

import numpy as np

from insertkit.demonstration import Demonstration
from insertkit.learning.dataset import read_steady
from insertkit.learning.demonstration import record_demonstration
from insertkit.learning.models import MisalignmentModel


def test_pipeline_writes_every_artefact_and_trains_on_contact_trials(pipeline) -> None:
    d = pipeline.dir
    for name in ("demo.csv", "skill.json", "data.h5", "model/model.json"):
        assert (d / name).exists(), name
    again = Demonstration.from_csv(d / "demo.csv")  # the fixture's demo was read from this file: compare a new recording
    np.testing.assert_array_equal(again.positions, record_demonstration(pipeline.config, seed=0).positions)
    data = read_steady(pipeline.data_path)
    assert len(data) == 120
    loaded = MisalignmentModel.load(pipeline.model_dir)
    w = data.wrench[~data.inserted][:5]
    np.testing.assert_allclose(loaded.predict(w), pipeline.model.predict(w))


def test_demonstrate_reuses_an_existing_file(pipeline, tmp_path) -> None:
    from insertkit.evaluation.pipeline import demonstrate

    path = tmp_path / "demo.csv"
    pipeline.demo.to_csv(path)
    again = demonstrate(pipeline.config, path=path, seed=123)  # a different seed: not rerun
    np.testing.assert_array_equal(again.t, pipeline.demo.t)
