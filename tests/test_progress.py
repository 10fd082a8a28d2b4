from insertkit.progress import trial_progress


def test_progress_bar_has_rate_and_eta_columns():
    bar = trial_progress(transient=True)
    names = [type(c).__name__ for c in bar.columns]
    assert "TimeRemainingColumn" in names and "MofNCompleteColumn" in names
    with bar:
        t = bar.add_task("x", total=3, status="")
        bar.update(t, advance=3)
    assert bar.tasks[0].finished
