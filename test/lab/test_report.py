"""The report machinery: a short suite end to end (run, record, measure, write), its rows and
results table, the README block, and the narrative's figures coming from the run."""

import json
import math
import re

import pytest

from pliobot_control.lab import report
from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.report import narrative, suite
from pliobot_control.lab.report.write import RESULTS_BEGIN, RESULTS_END, replace_results


def test_report_runs_a_short_scenario_and_writes_its_table(tmp_path):
    results = report.run_suite(["straight", "open-trot-quintic"], tmp_path, jobs=2,
                               progress=None, duration_s=0.3)
    for name in results:
        assert results[name]["returncode"] == 0, (tmp_path / f"{name}.log").read_text()
    readme = tmp_path / "repo" / "README.md"
    readme.parent.mkdir()
    readme.write_text(f"# intro\n{RESULTS_BEGIN}\nstale table\n{RESULTS_END}\n## after\n")
    written = report.write_report(results, tmp_path, suite_wall_s=1.0, jobs=2, readme=readme)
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
    # the results table: one row per stated result, our figure and the bound's verdict
    deviation = stored["straight"]["max_lateral_deviation_cm"]
    verdict = "meets" if abs(deviation) <= BOUNDS["straight"].limit else "misses"
    row = (f"| [straight](report.md#straight) | max lateral deviation | 0.4 cm (Fig. 32) | "
           f"{deviation:.3g} cm | {verdict} |")
    assert row in (tmp_path / "summary.md").read_text().splitlines()
    # and the README's block, linked into the report's folder, the rest of the file kept
    lines = readme.read_text().splitlines()
    assert lines[:2] == ["# intro", RESULTS_BEGIN] and lines[-2:] == [RESULTS_END, "## after"]
    assert "stale table" not in lines
    # one row per paper result, each run of it a linked cell with its figure and verdict
    assert (f"| straight line: max lateral deviation (Fig. 32) | <= 0.4 cm | "
            f"[straight {deviation:.3g} cm {verdict}](../report.md#straight) |") in lines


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

    monkeypatch.setattr(suite.subprocess, "Popen", FakeProcess)
    monkeypatch.setattr(suite.time, "sleep", lambda _: None)
    finished = []
    results = report.run_suite(["first", "second"], tmp_path, jobs=2, progress=finished.append)
    assert [line.split()[1] for line in finished] == ["second", "first"]
    assert list(results) == ["first", "second"]


def test_the_results_block_is_replaced_only_between_its_markers():
    text = f"a\n{RESULTS_BEGIN}\nold 1\nold 2\n{RESULTS_END}\nb\n"
    assert replace_results(text, ["| new |"]) == f"a\n{RESULTS_BEGIN}\n| new |\n{RESULTS_END}\nb\n"
    assert replace_results("a README without the block\n", ["| new |"]) is None
    assert replace_results(f"{RESULTS_END}\n{RESULTS_BEGIN}\n", ["| new |"]) is None   # reversed


def test_no_figure_is_typed_into_the_narrative():
    """Every digit of narrative.md outside its {placeholders} is the paper's numbering (Section,
    Eq., Fig.) or part of a formula; a measured or computed figure must be a placeholder."""
    text = re.sub(r"\{[^{}]*\}", "", narrative.TEMPLATE.read_text())
    allowed = (r"(Section|Eqs?\.|Figs?\.) \d+(-\d+)?", r"\^2", r"\[0, T/2\]", r"T/2", r"1/lm",
               r"S0", r"\b2 k delta", r"/ 2\b", r"omega = 0", r"0, 1, 2 and 3-4 feet",
               r"force > 0")
    for pattern in allowed:
        text = re.sub(pattern, "", text)
    assert re.findall(r".{0,30}\d.{0,30}", text) == []


def test_every_placeholder_is_filled_and_a_missing_figure_reads_n_a():
    names = {name for block in narrative.blocks().values()
             for name in re.findall(r"\{([a-z_]+)[:}]", block)}
    given = set(narrative.robot_figures()) | set(narrative.measured_figures({}))
    local = {"wall_s", "scenarios", "jobs", "robustness_runs", "returncode", "stem",
             "p_only_heading_deg", "max_start_deg", "quintic_deg", "cycloid_deg", "verdict",
             "below", "starts", "trot_airborne", "trot_one_foot", "pace_airborne",
             "pace_one_foot", "pace_bounce", "trot_bounce"}     # filled by write.py's sections
    assert names - given - local == set()
    assert narrative.render("pace_pair_starts", {"below": None, "starts": 7}) == \
        "Over the 7 perturbed starts of the last section the quintic's is below the cycloid's " \
        "in n/a of 7."


def test_the_narrative_follows_the_runs_figures():
    """Synthetic judged runs: the sentences carry their figures, and change with them."""
    runs = {
        "steering-trot": {"duration_s": 10.0, "yaw_step_count": 2.0, "step1_step_deg": 30.0,
                          "step1_rise_time_s": 0.31, "step2_step_deg": -45.0,
                          "step2_rise_time_s": 0.4237, "max_rise_time_s": 0.4237},
        "turn-left-trot": {"duration_s": 5.0, "turning_rate_ratio": 0.3712,
                           "skid_turning_rate_ratio": 0.8555},
        "turn-right-trot": {"duration_s": 5.0, "turning_rate_ratio": 0.4049,
                            "skid_turning_rate_ratio": 0.9333},
        "straight-pace-overlap": {"duration_s": 10.0, "max_lateral_deviation_cm": 0.35,
                                  "end_offset_x_cm": 50.0, "end_offset_y_cm": -1.0},
    }
    values = {**narrative.robot_figures(), **narrative.measured_figures(runs)}
    text = narrative.render("head", values)
    assert "a 45 deg step takes 0.42 s into its band (steering-trot)" in text
    assert "The simulated trot turns reach 0.37-0.40 of Eq. 39, 0.86-0.93 of the sliding" in text
    drift = math.degrees(math.atan2(1.0, 50.0))
    assert "The straight line meets its bound (0.35 cm)" in text
    assert f"walks {drift:.1f} deg off its heading" in text
    assert "The square then n/a its bound" in text                  # not in this suite
    assert f"sigma* = {values['sigma_star']:.2f} for our body" in text


def test_a_mirror_run_walks_the_mirror_image_and_needs_a_mirror_symmetric_setpoint():
    mirror = suite.mirror_run("open-trot-quintic", 0.1)
    assert mirror.sideways_m > 1e-5 and mirror.yaw_excursion_rad > 1e-3  # a motion to mirror
    assert mirror.position_error_m < 1e-9 and mirror.yaw_error_rad < 1e-9
    with pytest.raises(ValueError, match="not its own mirror image"):
        suite.mirror_run("steering", 0.1)
