"""`pliobot-study` and the gain study: a factor scales exactly the value a scenario file would
set by hand; the table's figures and margins are those of the runs it writes; a second
invocation runs nothing; a failing run is listed and the exit status says so; bad input is one
line naming the value. Short runs (--duration-s), both leg models.
"""

from __future__ import annotations

import json
import math

import pytest
import yaml

from pliobot_control.lab import gains, robustness
from pliobot_control.lab.gains import GainPoint, GainStudy
from pliobot_control.lab.robustness import Job
from pliobot_control.lab.study_cli import main
from pliobot_control.scenario import resolve

SHORT_S = 0.3


def test_a_gain_factor_runs_the_value_a_scenario_file_would_set(tmp_path):
    """Kp x2, Ki x0.5, S0 x0.75 on steering-trot (the `steering` profile) is, bit for bit, the
    run of a copy of the file with 8e-5 m/deg, 2.5e-7 m/(deg s) and 0.75 mm written in it."""
    point = GainPoint(kp=2.0, ki=0.5, base_step=0.75)
    study = GainStudy((point,), ("steering-trot",), (0.0,), ("piezo",), SHORT_S)
    scaled = robustness.run_one(study.jobs()[-1])
    document = yaml.safe_load(resolve("steering-trot").read_text())
    document["controller"] = {
        **(document.get("controller") or {}),
        "kp_m_per_deg": 8.0e-5,
        "ki_m_per_deg_s": 2.5e-7,
        "base_step_m": 0.75e-3,
    }
    path = tmp_path / "steering-trot.yaml"
    path.write_text(yaml.safe_dump(document))
    by_hand = robustness.run_one(
        Job(str(path), 0.0, robustness.leg_model_variants(("piezo",))[0], True, False, SHORT_S)
    )
    paper = robustness.run_one(study.jobs()[0])
    assert scaled.summary == by_hand.summary
    assert scaled.summary["yaw_step_count"] == by_hand.summary["yaw_step_count"]
    assert scaled.summary != paper.summary  # the factors changed the run


def test_the_designs_keep_the_papers_point_and_the_sampler_is_seeded_log_uniform():
    points = gains.sample(200, seed=7)
    assert points[0] == gains.PAPER and len(points) == 201
    assert points == gains.sample(200, seed=7) and points != gains.sample(200, seed=8)
    for name, (low, high) in gains.SAMPLE_RANGES.items():
        logs = [math.log(getattr(p, name)) for p in points[1:]]
        assert all(math.log(low) <= v <= math.log(high) for v in logs)
        # log-uniform: the mean of the logs near the range's middle (200 draws: sd ~ 0.02 span)
        middle = 0.5 * (math.log(low) + math.log(high))
        assert abs(sum(logs) / len(logs) - middle) < 0.1 * (math.log(high) - math.log(low))
    assert gains.grid(kp=(0.5, 2.0)) == [gains.PAPER, GainPoint(kp=0.5), GainPoint(kp=2.0)]
    assert len(gains.grid(kp=(0.5, 2.0), ki=(0.5, 1.0, 2.0))) == 2 * 3 + 1  # + the paper's
    assert gains.axes(kp=(0.5, 2.0), ki=(1.0,), kd=(1000.0,)) == [
        gains.PAPER,
        GainPoint(kp=0.5),
        GainPoint(kp=2.0),
        GainPoint(kd=1000.0),
    ]


def _cli(tmp_path, *args):
    return main(
        [
            "gains",
            "--out",
            str(tmp_path / "out"),
            "--cache",
            str(tmp_path / "cache"),
            "--scenarios",
            "straight-trot",
            "square-trot",
            "--yaw-mrad",
            "0,3",
            "--duration-s",
            str(SHORT_S),
            "--leg-models",
            "piezo",
            "rigid",
            *args,
        ]
    )


def test_pliobot_study_gains_judges_every_run_and_resumes_from_its_cache(tmp_path, capsys):
    assert _cli(tmp_path, "--kp", "0.5,1,2") == 0
    first = capsys.readouterr().err
    assert "[gains] 3 gain points x 2 leg model(s) x 2 scenarios x 2 starts = 24 core runs" in first
    assert first.count(" mrad: ") == 24 and "cached" not in first  # piped: a line per run
    out = tmp_path / "out"
    md = (out / "gains.md").read_text()
    runs = json.loads((out / "gains-runs.json").read_text())
    assert len(runs) == 24 and (out / "gains.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # Every table cell from the runs' own figures: worst |figure| over the starts, the margin
    rows = {}
    for run in runs:
        leg, label = run["variant"].split(" ", 1)
        bound = gains.bound_of(run["scenario"])
        value = run["summary"].get(bound.key)
        upright = run["summary"].get("tipped_over_at_s") is None and value is not None
        rows.setdefault((leg, label), {}).setdefault(run["scenario"], []).append(
            abs(value) if upright else None
        )
    assert len(rows) == 6
    for (leg, label), by_scenario in rows.items():
        cells, margins = [], []
        for name in ("straight-trot", "square-trot"):
            values, bound = by_scenario[name], gains.bound_of(name)
            worst = None if None in values else max(values)
            met = sum(v is not None and v <= bound.limit for v in values)
            cells.append(("n/a" if worst is None else f"{worst:.3g}") + f" ({met}/2)")
            margins.append(-math.inf if worst is None else (bound.limit - worst) / bound.limit)
        factors = (
            label.replace("Kp x", "")
            .replace("Ki x", "")
            .replace("Kd x", "")
            .replace("S0 x", "")
            .split()
        )
        margin = min(margins)
        text = "tipped/none" if math.isinf(margin) else f"{margin * 100:+.0f} %"
        paper = " (paper)" if factors[0] == "1" else ""
        row = (
            f"| {factors[0]}{paper} | {' | '.join(factors[1:])} | {' | '.join(cells)} | {text} | "
            f"{'meets' if margin >= 0 else 'misses'} |"
        )
        section = md.split(f"### {leg} legs")[1].split("###")[0]
        assert row in section, row
    # Run again: nothing runs, the same table
    assert _cli(tmp_path, "--kp", "0.5,1,2") == 0
    second = capsys.readouterr().err
    assert second.count(" mrad: cached") == 24
    assert "24 of 24 runs from the cache" in (out / "gains.md").read_text()
    assert (out / "gains.md").read_text().split("### piezo")[1] == md.split("### piezo")[1]


def test_a_failed_run_is_listed_and_the_exit_status_says_so(tmp_path, capsys):
    document = yaml.safe_load(resolve("straight-trot").read_text())
    document.setdefault("sim", {}).setdefault("sim", {})["leg_damping_ratio"] = -5.0
    bad = tmp_path / "bad-damping.yaml"
    bad.write_text(yaml.safe_dump(document))
    status = main(
        [
            "robustness",
            "--out",
            str(tmp_path / "out"),
            "--no-cache",
            "--scenarios",
            "straight-trot",
            str(bad),
            "--yaw-mrad",
            "0",
            "--duration-s",
            str(SHORT_S),
            "--leg-models",
            "piezo",
        ]
    )
    assert status == 1
    err = capsys.readouterr().err
    assert "1 of 2 runs finished (1 failed)" in err
    md = (tmp_path / "out" / "robustness.md").read_text()
    assert f"- piezo {bad} 0 mrad: ParameterError: parameter 'sim.leg_damping_ratio' = -5.0" in md
    assert "| piezo | straight-trot | max lateral deviation, cm |" in md


@pytest.mark.parametrize(
    "args, message",
    [
        (["--kp", "-1"], "gain factor kp = -1.0 must be a finite number >= 0"),
        (
            ["--kp", "1e5"],
            "gain point Kp x1e+05 Ki x1 Kd x1 S0 x1 in straight-trot: parameter "
            "'controller.kp_m_per_deg'",
        ),
        (["--scenarios", "open-trot-quintic"], "scenario 'open-trot-quintic' is open loop"),
        (["--scenarios", "turn-left"], "scenario 'turn-left' has no bound"),
        (["--jobs", "0"], "--jobs = 0 must be >= 1"),
        (["--axes", "--sample", "3"], "--sample and --axes are two designs"),
    ],
)
def test_bad_input_is_one_line_naming_it_and_nothing_runs(tmp_path, capsys, args, message):
    status = main(["gains", "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "c"), *args])
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and message in err[0], err
    assert not (tmp_path / "out").exists() and not (tmp_path / "c").exists()
