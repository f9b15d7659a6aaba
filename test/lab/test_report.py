"""One short scenario end to end through the report machinery: run, record, measure, write."""

import json

import pytest

from pliobot_control.lab import report


def test_report_runs_a_short_scenario_and_writes_its_table(tmp_path):
    results = report.run_suite(["straight", "open-trot-quintic"], tmp_path, jobs=2,
                               progress=None, duration_s=0.3)
    for name in results:
        assert results[name]["returncode"] == 0, (tmp_path / f"{name}.log").read_text()
    written = report.write_report(results, tmp_path, suite_wall_s=1.0, jobs=2)
    assert (tmp_path / "open-trot-quintic.png").stat().st_size > 1000
    assert "| max abs yaw | within +-10 deg (Fig. 27) |" in (tmp_path / "report.md").read_text()
    # read, judged and drawn two at a time, the same numbers as one at a time
    (tmp_path / "serial").mkdir()
    assert report.write_report(results, tmp_path / "serial", suite_wall_s=1.0, jobs=1) == written
    text = (tmp_path / "report.md").read_text()
    assert "## straight" in text and "| max lateral deviation | 0.4 cm (Fig. 32) |" in text
    assert (tmp_path / "straight.png").stat().st_size > 1000
    stored = json.loads((tmp_path / "metrics.json").read_text())
    assert stored["straight"]["odom_samples"] == 301.0  # ticks 0..300 of a 0.3 s run
    assert stored == json.loads(json.dumps(written, default=str))
    # the support table, from the recorded foot contacts: shares of the ticks that add up to 1
    shares = [stored["straight"][key] for key in report.SUPPORT_KEYS]
    assert sum(shares) == pytest.approx(1.0, abs=1e-12)
    assert "| straight | pace | " + " | ".join(f"{v:.2f}" for v in shares) in text


def test_robustness_table_counts_bounds_and_tipping():
    """markdown() on synthetic runs: the range, the runs within the bound, the tipped ones."""
    from pliobot_control.lab.robustness import Run, markdown

    runs = [Run("straight-trot", 0.0, True, {"max_lateral_deviation_cm": 0.3}),
            Run("straight-trot", 1.0, True, {"max_lateral_deviation_cm": 0.5}),
            Run("straight-trot", -1.0, True, {"max_lateral_deviation_cm": 0.4,
                                               "tipped_over_at_s": 2.0})]
    table = "\n".join(markdown(runs))
    assert "| straight-trot | max lateral deviation, cm | 0.3 .. 0.5 | 2 of 3 (<= 0.4) | 1 of 3 |" \
        in table
    assert "0, 1, -1 mrad" in table


def test_pace_pairs_compare_quintic_and_cycloid_at_the_same_start():
    """Fig. 26's claim per start: synthetic runs, one start where the cycloid is below, one start
    without its cycloid run (not counted)."""
    from pliobot_control.lab.robustness import Run, pace_pairs

    runs = [Run("open-pace-quintic", 0.0, True, {"max_abs_yaw_deg": 10.0}),
            Run("open-pace-cycloid", 0.0, True, {"max_abs_yaw_deg": 20.0}),
            Run("open-pace-quintic", 1.0, True, {"max_abs_yaw_deg": 30.0}),
            Run("open-pace-cycloid", 1.0, True, {"max_abs_yaw_deg": 25.0}),
            Run("open-pace-quintic", 3.0, True, {"max_abs_yaw_deg": 1.0}),
            Run("straight-trot", 3.0, True, {"max_abs_yaw_deg": 5.0})]
    assert pace_pairs(runs) == (1, 2)


def test_robustness_variant_reaches_the_sim_and_typos_are_refused():
    """A robot variant changes the run (open-loop trot on a 20 mm track walks differently from
    the 14 mm default) and is named in the Run; a key no sim parameter has is refused by name."""
    from pliobot_control.lab.robustness import Variant, run_one

    default = run_one(("open-trot-quintic", 0.0))
    wide = run_one(("open-trot-quintic", 0.0, Variant("track 20 mm", (("body.leg_mount_y_m", 10e-3),))))
    assert (default.variant, wide.variant) == ("default", "track 20 mm")
    assert wide.summary["end_offset_cm"] != default.summary["end_offset_cm"]
    with pytest.raises(ValueError, match=r"unknown sim parameter\(s\) body\.leg_mount_yy_m"):
        run_one(("open-trot-quintic", 0.0, Variant("typo", (("body.leg_mount_yy_m", 10e-3),))))


def test_suite_results_come_in_suite_order_whatever_finishes_first(tmp_path, monkeypatch):
    """The report lists scenarios as the suite names them: here the first one finishes last."""
    polls = {"first": 3, "second": 0}   # polls before each process reports its exit

    class FakeProcess:
        def __init__(self, cmd, **_):
            self.name = cmd[-3]
            self.returncode = None

        def poll(self):
            if polls[self.name] > 0:
                polls[self.name] -= 1
                return None
            self.returncode = 0
            return 0

    monkeypatch.setattr(report.subprocess, "Popen", FakeProcess)
    monkeypatch.setattr(report.time, "sleep", lambda _: None)
    finished = []
    results = report.run_suite(["first", "second"], tmp_path, jobs=2, progress=finished.append)
    assert [line.split()[1] for line in finished] == ["second", "first"]
    assert list(results) == ["first", "second"]
