"""The report machinery: a short suite end to end (run, record, measure, write), its rows and
results table, the README block, and the narrative's figures coming from the run."""

import dataclasses
import json
import math
import os
import re
from pathlib import Path

import pytest
import yaml

from pliobot_control.lab.judge import BOUNDS
from pliobot_control.lab.report import cli, graph_child, narrative, suite
from pliobot_control.lab.report.graph_child import GraphRunServer, run_suite
from pliobot_control.lab.report.suite import LEG_MODELS
from pliobot_control.lab.report.write import (
    RESULTS_BEGIN,
    RESULTS_END,
    SUPPORT_KEYS,
    measure_recording,
    recording_job,
    replace_results,
    write_report,
)
from pliobot_control.scenario import resolve


def test_report_runs_a_short_scenario_and_writes_its_table(tmp_path):
    """Two scenarios in both leg models through the graph, 0.3 s: recorded, judged, drawn, with
    a column per leg model in every table and the README's block."""
    results = run_suite(
        ["straight", "open-trot-quintic"],
        tmp_path,
        jobs=2,
        progress=None,
        duration_s=0.3,
        leg_models=LEG_MODELS,
    )
    assert list(results) == list(LEG_MODELS)
    for leg, runs in results.items():
        for name in runs:
            assert runs[name]["returncode"] == 0, (tmp_path / f"{name}.{leg}.log").read_text()
            written = yaml.safe_load(Path(runs[name]["scenario"]).read_text())
            assert written["sim"]["sim"]["leg_compliance"] == leg  # the leg model, by name
    readme = tmp_path / "repo" / "README.md"
    readme.parent.mkdir()
    readme.write_text(f"# intro\n{RESULTS_BEGIN}\nstale table\n{RESULTS_END}\n## after\n")
    written = write_report(results, tmp_path, suite_wall_s=1.0, jobs=2, readme=readme)
    for leg in LEG_MODELS:
        assert (tmp_path / f"open-trot-quintic.{leg}.png").stat().st_size > 1000
    text = (tmp_path / "report.md").read_text()
    assert (
        "| metric | paper | compliant legs (piezo) | verdict | rigid legs (the paper's) | "
        "verdict |" in text
    )
    assert "| max abs yaw | within +-10 deg (Fig. 27) |" in text
    # read, judged and drawn two at a time, the same numbers as one at a time
    (tmp_path / "serial").mkdir()
    assert write_report(results, tmp_path / "serial", suite_wall_s=1.0, jobs=1) == written
    # measured as each run ended (pliobot-report's workers), then written: the same again
    (tmp_path / "early").mkdir()
    early = {
        (leg, name): measure_recording(recording_job(tmp_path / "early", leg, name, result))
        for leg, runs in results.items()
        for name, result in runs.items()
    }
    assert (
        write_report(results, tmp_path / "early", suite_wall_s=1.0, jobs=1, summaries=early)
        == written
    )
    early[("piezo", "straight")] = {**early[("piezo", "straight")], "odom_samples": -1.0}
    taken = write_report(
        results, tmp_path / "early", suite_wall_s=1.0, jobs=1, summaries=early
    )  # a given summary is used, not redone
    assert taken["runs"]["piezo"]["straight"]["odom_samples"] == -1.0
    assert "## straight" in text and "| max lateral deviation | 0.4 cm (Fig. 32) |" in text
    stored = json.loads((tmp_path / "metrics.json").read_text())
    assert stored == json.loads(json.dumps(written, default=str))
    piezo, rigid = stored["runs"]["piezo"]["straight"], stored["runs"]["rigid"]["straight"]
    assert piezo["odom_samples"] == rigid["odom_samples"] == 301.0  # ticks 0..300 of a 0.3 s run
    assert piezo["max_lateral_deviation_cm"] != rigid["max_lateral_deviation_cm"]
    # the support table, from the recorded foot contacts: shares of the ticks that add up to 1
    shares = [piezo[key] for key in SUPPORT_KEYS]
    assert sum(shares) == pytest.approx(1.0, abs=1e-12)
    assert "| straight | piezo | pace | " + " | ".join(f"{v:.2f}" for v in shares) in text
    # the results table: one row per stated result, our figure and the verdict per leg model
    cells = []
    for summary in (piezo, rigid):
        deviation = summary["max_lateral_deviation_cm"]
        ok = summary["tipped_over_at_s"] is None and abs(deviation) <= BOUNDS["straight"].limit
        figure = (
            f"tipped over at {summary['tipped_over_at_s']:.2f} s"
            if summary["tipped_over_at_s"] is not None
            else f"{deviation:.3g} cm"
        )
        cells.append((figure, "meets" if ok else "misses"))
    row = (
        f"| [straight](report.md#straight) | max lateral deviation | 0.4 cm (Fig. 32) | "
        f"{cells[0][0]} | {cells[0][1]} | {cells[1][0]} | {cells[1][1]} |"
    )
    assert row in (tmp_path / "summary.md").read_text().splitlines()
    # and the README's block, linked into the report's folder, the rest of the file kept
    lines = readme.read_text().splitlines()
    assert lines[:2] == ["# intro", RESULTS_BEGIN] and lines[-2:] == [RESULTS_END, "## after"]
    assert "stale table" not in lines
    # one row per paper result, a column per leg model, each run a linked cell
    assert (
        f"| straight line: max lateral deviation (Fig. 32) | <= 0.4 cm | "
        f"[straight {cells[0][0]}: {cells[0][1]}](../report.md#straight) | "
        f"[straight {cells[1][0]}: {cells[1][1]}](../report.md#straight) |"
    ) in lines
    # With the robustness study (the cores, the same 0.3 s, two starts and the probe): its table
    # in report.md, and the spreads in metrics.json, computed here from the runs' own figures.
    from pliobot_control.lab import robustness

    runs = robustness.study(
        ["straight", "open-trot-quintic"],
        (0.0, 1.0),
        processes=2,
        variants=robustness.leg_model_variants(LEG_MODELS),
        probe=True,
        stop_when_tipped=True,
        duration_s=0.3,
    )
    (tmp_path / "study").mkdir()
    studied = write_report(
        results, tmp_path / "study", suite_wall_s=1.0, jobs=1, robustness_runs=runs
    )
    key = "max_lateral_deviation_cm"
    starts = sorted(
        r.summary[key]
        for r in runs
        if (r.variant, r.scenario) == ("piezo", "straight") and r.yaw0_mrad in (0.0, 1.0)
    )
    nominal = next(
        r for r in runs if (r.variant, r.scenario, r.yaw0_mrad) == ("piezo", "straight", 0.0)
    )
    assert nominal.summary[key] == piezo[key]  # the cores' 0 mrad run is the graph's, bit for bit
    spread = studied["starts"]["piezo"]["straight"][key]
    assert (spread["min"], spread["median"], spread["max"]) == (
        starts[0],
        0.5 * (starts[0] + starts[1]),
        starts[1],
    )
    table = (tmp_path / "study" / "report.md").read_text()
    assert "| leg model | scenario | metric | min / median / max |" in table
    assert "| piezo | straight | max lateral deviation, cm | " in table


def _run(scenario, yaw0, summary, variant="default"):
    from pliobot_control.lab.robustness import Run

    return Run(scenario, yaw0, True, summary, variant)


def test_robustness_table_counts_bounds_tipping_and_reproducibility():
    """markdown() on synthetic runs: min / median / max of the upright starts, the starts within
    the bound (a tipped one never is), the tipped ones, and 'exact' when the probe start gives
    the nominal figure, 'chaotic' when it does not."""
    from pliobot_control.lab.robustness import PROBE_MRAD
    from pliobot_control.lab.study_figures import markdown

    runs = [
        _run("straight-trot", 0.0, {"max_lateral_deviation_cm": 0.3}),
        _run("straight-trot", 1.0, {"max_lateral_deviation_cm": 0.5}),
        _run("straight-trot", -1.0, {"max_lateral_deviation_cm": 0.35}),
        _run("straight-trot", 3.0, {"max_lateral_deviation_cm": 0.1, "tipped_over_at_s": 2.0}),
        _run("straight-trot", PROBE_MRAD, {"max_lateral_deviation_cm": 0.3 * (1 + 1e-9)}),
        _run("straight", 0.0, {"max_lateral_deviation_cm": 1.0}, "rigid"),
        _run("straight", PROBE_MRAD, {"max_lateral_deviation_cm": 1.1}, "rigid"),
    ]
    table = "\n".join(markdown(runs))
    assert (
        "| default | straight-trot | max lateral deviation, cm | 0.3 / 0.35 / 0.5 | 2 of 4 "
        "(<= 0.4) | 1 of 4 | exact |" in table
    )
    assert (
        "| rigid | straight | max lateral deviation, cm | 1 / 1 / 1 | 0 of 1 (<= 0.4) | "
        "0 of 1 | chaotic |" in table
    )
    assert "0, 1, -1, 3 mrad" in table


def test_a_chaotic_figure_is_a_distribution_and_an_exact_one_a_number():
    """Row.cells: a figure the probe leaves unchanged is the run's, marked exact; one it changes
    is min / median / max over the starts, its verdict counted over them."""
    from pliobot_control.lab.report.rows import rows_for
    from pliobot_control.lab.robustness import PROBE_MRAD
    from pliobot_control.lab.study_figures import spread

    row = next(r for r in rows_for("straight") if r.result)
    values = (0.2, 0.5, 0.3, 1.2, 0.35)
    runs = [_run("straight", p, {row.key: v}) for p, v in zip((0.0, 1.0, -1.0, 3.0, -3.0), values)]
    chaotic = spread(runs + [_run("straight", PROBE_MRAD, {row.key: 0.25})], row.key, 0.4)
    assert chaotic.exact is False and (chaotic.low, chaotic.median, chaotic.high) == (
        0.2,
        0.35,
        1.2,
    )
    assert row.cells({row.key: 0.2}, chaotic) == (
        "0.2 / 0.35 / 1.2 cm (chaotic)",
        "meets in 3, misses in 2 of 5 starts",
    )
    exact = spread(runs + [_run("straight", PROBE_MRAD, {row.key: 0.2})], row.key, 0.4)
    assert exact.exact is True
    assert row.cells({row.key: 0.2}, exact) == ("0.2 cm, exact", "meets")
    tipped = spread(
        [_run("straight", p, {"tipped_over_at_s": 0.5}) for p in (0.0, 1.0)]
        + [_run("straight", PROBE_MRAD, {"tipped_over_at_s": 0.5})],
        row.key,
        0.4,
    )
    assert (tipped.tipped, tipped.met, tipped.exact) == (2, 0, True)


def test_a_study_run_that_tips_over_stops_there():
    """Rigid legs tip the paper's straight pace within the first second: the core run is stopped
    at the tick the tilt passes 60 deg, not run for its 10 s."""
    from pliobot_control.lab.robustness import leg_model_variants, run_one
    from pliobot_control.lab.study_figures import tipped

    rigid = leg_model_variants(("rigid",))[0]
    run = run_one(("straight", 0.0, rigid, True))
    assert tipped(run) and run.summary["tipped_over_at_s"] < 1.0
    assert run.summary["max_tilt_deg"] > 60.0 and "duration_s" not in run.summary


def test_the_probe_tells_a_periodic_gait_from_a_chaotic_one(tmp_path):
    """A start 1e-12 rad off leaves the open-loop trot's figures unchanged to 1e-6 of themselves
    after 1 s, and changes the pace's after 2 s."""
    from pliobot_control.lab.robustness import PROBE_MRAD, run_one
    from pliobot_control.lab.study_figures import spread

    exact = {}
    for name, seconds in (("open-trot-quintic", 1.0), ("open-pace-quintic", 2.0)):
        document = yaml.safe_load(resolve(name).read_text())
        document["duration_s"] = seconds
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump(document))
        runs = [run_one((str(path), 0.0)), run_one((str(path), PROBE_MRAD))]
        runs = [dataclasses.replace(r, scenario=name) for r in runs]
        exact[name] = spread(runs, "max_abs_yaw_deg").exact
    assert exact == {"open-trot-quintic": True, "open-pace-quintic": False}


def test_pace_pairs_compare_quintic_and_cycloid_at_the_same_start():
    """Fig. 26's claim per start: synthetic runs, one start where the cycloid is below, one start
    without its cycloid run (not counted)."""
    from pliobot_control.lab.robustness import Run
    from pliobot_control.lab.study_figures import pace_pairs

    runs = [
        Run("open-pace-quintic", 0.0, True, {"max_abs_yaw_deg": 10.0}),
        Run("open-pace-cycloid", 0.0, True, {"max_abs_yaw_deg": 20.0}),
        Run("open-pace-quintic", 1.0, True, {"max_abs_yaw_deg": 30.0}),
        Run("open-pace-cycloid", 1.0, True, {"max_abs_yaw_deg": 25.0}),
        Run("open-pace-quintic", 3.0, True, {"max_abs_yaw_deg": 1.0}),
        Run("straight-trot", 3.0, True, {"max_abs_yaw_deg": 5.0}),
    ]
    assert pace_pairs(runs) == (1, 2)


def test_robustness_variant_reaches_the_sim_and_typos_are_refused():
    """A robot variant changes the run (open-loop trot on a 20 mm track walks differently from
    the 14 mm default) and is named in the Run; a key no sim parameter has is refused by name."""
    from pliobot_control.lab.robustness import Variant, run_one

    default = run_one(("open-trot-quintic", 0.0))
    wide = run_one(
        ("open-trot-quintic", 0.0, Variant("track 20 mm", (("body.leg_mount_y_m", 10e-3),)))
    )
    assert (default.variant, wide.variant) == ("default", "track 20 mm")
    assert wide.summary["end_offset_cm"] != default.summary["end_offset_cm"]
    with pytest.raises(ValueError, match=r"unknown sim parameter\(s\) body\.leg_mount_yy_m"):
        run_one(("open-trot-quintic", 0.0, Variant("typo", (("body.leg_mount_yy_m", 10e-3),))))


def test_suite_results_come_in_suite_order_whatever_finishes_first(tmp_path, monkeypatch):
    """The report lists scenarios as the suite names them: here the first one finishes last."""
    polls = {"first": 3, "second": 0}  # polls before each process reports its exit

    class FakeProcess:
        def __init__(self, argv):
            self.name = Path(argv[0]).stem.split(".")[0]

        @property
        def exitcode(self):
            if polls[self.name] > 0:
                polls[self.name] -= 1
                return None
            return 0

        def join(self):
            pass

    class FakeServer:
        def start(self, argv, log_path, env):
            return FakeProcess(argv)

    monkeypatch.setattr(graph_child, "GraphRunServer", FakeServer)
    monkeypatch.setattr(graph_child.time, "sleep", lambda _: None)
    monkeypatch.setattr(
        graph_child, "run_file", lambda name, leg, out, duration: out / f"{name}.{leg}.yaml"
    )
    finished = []
    results = run_suite(
        ["first", "second"], tmp_path, jobs=2, progress=finished.append, leg_models=("piezo",)
    )
    assert [line.split()[1].split(".")[0] for line in finished] == ["second", "first"]
    assert list(results["piezo"]) == ["first", "second"]


def test_the_results_block_is_replaced_only_between_its_markers():
    text = f"a\n{RESULTS_BEGIN}\nold 1\nold 2\n{RESULTS_END}\nb\n"
    assert replace_results(text, ["| new |"]) == f"a\n{RESULTS_BEGIN}\n| new |\n{RESULTS_END}\nb\n"
    assert replace_results("a README without the block\n", ["| new |"]) is None
    assert replace_results(f"{RESULTS_END}\n{RESULTS_BEGIN}\n", ["| new |"]) is None  # reversed


def test_only_a_report_written_to_docs_report_rewrites_the_readme_by_default(tmp_path, monkeypatch):
    """The README's results links name docs/report's files: a report written elsewhere (a
    scratch run) must not point them there."""
    monkeypatch.chdir(tmp_path)
    assert cli._is_docs_report(Path("docs/report"))
    assert cli._is_docs_report(tmp_path / "docs" / "report")
    assert not cli._is_docs_report(Path("out/report"))
    assert not cli._is_docs_report(tmp_path / "docs")


def test_no_figure_is_typed_into_the_narrative():
    """Every digit of narrative.md outside its {placeholders} is the paper's numbering (Section,
    Eq., Fig.) or part of a formula; a measured or computed figure must be a placeholder."""
    text = re.sub(r"\{[^{}]*\}", "", narrative.TEMPLATE.read_text())
    allowed = (
        r"(Section|Table|Eqs?\.|Figs?\.) \d+(\.\d+)*(-\d+)?",
        r"\^2",
        r"\[0, T/2\]",
        r"T/2",
        r"1/lm",
        r"S0",
        r"\b2 k delta",
        r"/ 2\b",
        r"omega = 0",
        r"0, 1, 2 and 3-4 feet",
        r"force > 0",
    )
    for pattern in allowed:
        text = re.sub(pattern, "", text)
    assert re.findall(r".{0,30}\d.{0,30}", text) == []


def test_every_placeholder_is_filled_and_a_missing_figure_reads_n_a():
    names = {
        name
        for block in narrative.blocks().values()
        for name in re.findall(r"\{([a-z_]+)[:}]", block)
    }
    given = set(narrative.robot_figures()) | set(
        narrative.measured_figures({leg: {} for leg in LEG_MODELS})
    )
    local = {
        "wall_s",
        "scenarios",
        "leg_models",
        "jobs",
        "robustness_runs",
        "returncode",
        "stem",
        "p_only_heading_deg",
        "max_start_deg",
        "quintic_deg",
        "cycloid_deg",
        "verdict",
        "below",
        "starts",
        "trot_airborne",
        "trot_one_foot",
        "pace_airborne",
        "pace_one_foot",
        "pace_bounce",
        "trot_bounce",
        "leg_model",
        "same",
        "compared",
        "graph_legs",
        "core_legs",
        "clearance_mm",
    }  # filled by write.py's sections
    assert names - given - local == set()
    assert (
        narrative.render("pace_pair_starts", {"below": None, "starts": 7})
        == "Over the perturbed starts of the last section with both runs upright, the quintic's "
        "is below the cycloid's in n/a of 7."
    )


def test_the_narrative_follows_the_runs_figures():
    """Synthetic judged runs: the sentences carry their figures, and change with them."""
    runs = {
        "steering-trot": {
            "duration_s": 10.0,
            "yaw_step_count": 2.0,
            "step1_step_deg": 30.0,
            "step1_rise_time_s": 0.31,
            "step2_step_deg": -45.0,
            "step2_rise_time_s": 0.4237,
            "max_rise_time_s": 0.4237,
        },
        "turn-left-trot": {
            "duration_s": 5.0,
            "turning_rate_ratio": 0.3712,
            "skid_turning_rate_ratio": 0.8555,
        },
        "turn-right-trot": {
            "duration_s": 5.0,
            "turning_rate_ratio": 0.4049,
            "skid_turning_rate_ratio": 0.9333,
        },
        "straight-pace-overlap": {
            "duration_s": 10.0,
            "max_lateral_deviation_cm": 0.35,
            "end_offset_x_cm": 50.0,
            "end_offset_y_cm": -1.0,
        },
    }
    values = {**narrative.robot_figures(), **narrative.measured_figures({"piezo": runs})}
    text = narrative.render("head", values)
    assert "a 45 deg step takes 0.424 s into its band (steering-trot)" in text
    assert (
        "The simulated trot turns (compliant legs) reach 0.37-0.40 of Eq. 39, 0.86-0.93 of "
        "the sliding" in text
    )
    drift = math.degrees(math.atan2(1.0, 50.0))
    assert "The straight line meets its bound (0.35 cm)" in text
    assert f"walks {drift:.1f} deg off its heading" in text
    assert "The square then n/a its bound" in text  # not in this suite
    assert f"sigma* = {values['sigma_star']:.2f} for compliant legs" in text


def test_a_mirror_run_walks_the_mirror_image_and_needs_a_mirror_symmetric_setpoint():
    mirror = suite.mirror_run("open-trot-quintic", 0.1)
    assert mirror.sideways_m > 1e-5 and mirror.yaw_excursion_rad > 1e-3  # a motion to mirror
    assert mirror.position_error_m < 1e-9 and mirror.yaw_error_rad < 1e-9
    with pytest.raises(ValueError, match="not its own mirror image"):
        suite.mirror_run("steering", 0.1)


def test_a_forked_graph_run_keeps_pliobot_runs_exit_status_and_its_own_log(tmp_path):
    """graph_child.GraphRunServer: a run forked warm exits with pliobot-run's status (here 2, a
    scenario that does not exist) and writes its output, Python's and C's, to its own log."""
    log = tmp_path / "missing.log"
    process = GraphRunServer().start(
        [str(tmp_path / "missing.yaml")],
        log,
        dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"),
    )
    process.join()
    assert process.exitcode == 2
    assert "pliobot-run:" in log.read_text() and "missing" in log.read_text()


def test_a_designed_run_is_judged_by_the_scenario_it_was_designed_from():
    from pliobot_control.lab import design
    from pliobot_control.lab.report.rows import designed_from, paper_family, rows_for
    from pliobot_control.scenario import load_scenario

    assert set(design.designed_suite()) <= set(suite.SUITE)
    for stem in design.designed_suite():
        base = designed_from(stem)
        assert base != stem and base + design.DESIGNED_SUFFIX == stem
        assert rows_for(stem) == rows_for(base) and rows_for(stem), stem
        assert paper_family(stem) == paper_family(base)
        designed, original = load_scenario(stem), load_scenario(base)
        assert designed.mission == original.mission and designed.sim == original.sim
        assert designed.controller_config().gait == original.controller_config().gait
    assert paper_family("circle-trot-designed") == "circle"
    circle = rows_for("circle-trot-designed")[0]
    assert circle.result and circle.key == BOUNDS["circle"].key == "end_offset_cm"
    assert circle.judge({"end_offset_cm": 0.19}) == "meets"
    assert circle.judge({"end_offset_cm": 0.21}) == "misses"
