"""Every code example of README.md and docs/ runs, so the docs cannot drift from the code.

The fenced blocks are collected from the Markdown itself:

- ``python``: executed, each in a fresh namespace in a temporary working directory;
- ``sh``: every ``quartercar`` command is parsed by the real command-line parser (an
  unknown option or a bad value fails), every ``make`` target must exist in the Makefile,
  and the README's first run is run for real (the main job and the test suite, the other
  README commands, are what CI runs);
- ``toml``: loaded by the loader of the command the page documents (a ``[grid]`` fragment
  together with the study file before it);
- untagged blocks are diagrams, equations and transcripts: a transcript's ``$ quartercar``
  line is parsed like a shell example.

A new fenced language fails :func:`test_every_block_is_of_a_known_kind` until it is given a
way to run here.
"""

from __future__ import annotations

import re
import shlex
import shutil
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import pytest

from quartercar_mj.app import cli

ROOT = Path(__file__).resolve().parent.parent
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
FENCE = re.compile(r"^```(\w*)\n(.*?)^```", re.M | re.S)
KINDS = {"python", "sh", "toml", ""}


@dataclass(frozen=True)
class Block:
    page: Path
    line: int
    lang: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}:{self.line}"


def blocks() -> list[Block]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for m in FENCE.finditer(text):
            out.append(Block(page, text.count("\n", 0, m.start()) + 1, m.group(1), m.group(2)))
    return out


ALL = blocks()


def of(lang: str) -> list[Block]:
    return [b for b in ALL if b.lang == lang]


def _ids(bs: list[Block]) -> list[str]:
    return [b.id for b in bs]


def test_every_block_is_of_a_known_kind():
    assert {b.lang for b in ALL} <= KINDS, [b.id for b in ALL if b.lang not in KINDS]
    assert len(of("python")) >= 4 and len(of("sh")) >= 4 and len(of("toml")) >= 2


@pytest.mark.parametrize("block", of("python"), ids=_ids(of("python")))
def test_python_examples_run(block: Block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # A module of its own in sys.modules: dataclasses and pickling look classes up there.
    module = types.ModuleType("doc_example")
    monkeypatch.setitem(sys.modules, module.__name__, module)
    exec(compile(block.text, block.id, "exec"), module.__dict__)


def shell_commands(text: str) -> list[str]:
    """Logical lines of a shell block: continuations joined, comments and loops' syntax dropped."""
    joined = re.sub(r"\\\n\s*", " ", text)
    out = []
    for line in joined.splitlines():
        line = line.split(" #", 1)[0].strip()
        if line.startswith("#") or not line:
            continue
        if line.startswith("for ") or line == "done":
            continue
        out.append(line.removeprefix("$ "))
    return out


def quartercar_argv(command: str) -> list[str] | None:
    words = shlex.split(command.replace("$V", "10"))
    for i, word in enumerate(words):
        if Path(word).name == "quartercar":
            return words[i + 1 :]
    return None


def _makefile_targets() -> set[str]:
    return set(re.findall(r"^([A-Za-z][\w.-]*):", (ROOT / "Makefile").read_text(), re.M))


SHELL = [(b, c) for b in of("sh") for c in shell_commands(b.text)] + [
    (b, c) for b in of("") for c in shell_commands(b.text) if c.startswith("quartercar ") and "$ " + c in b.text
]


@pytest.mark.parametrize("block,command", SHELL, ids=[f"{b.id}:{c.split()[0]}" for b, c in SHELL])
def test_shell_examples_parse(block: Block, command: str):
    if command.startswith("make "):
        assert set(command.split()[1:]) <= _makefile_targets(), command
        return
    argv = quartercar_argv(command)
    assert argv is not None, f"{block.id}: not a quartercar or make command: {command!r}"
    try:
        args = cli.build_parser().parse_args(argv)
    except SystemExit as exc:  # argparse's one-line error went to stderr
        pytest.fail(f"{block.id}: {command!r} does not parse (exit {exc.code})")
    assert callable(args.func)


def _readme_tour() -> list[list[str]]:
    start = (ROOT / "README.md").read_text().index("## Quick tour")
    tour = [
        b
        for b in of("sh")
        if b.page.name == "README.md" and b.line > (ROOT / "README.md").read_text().count("\n", 0, start)
    ]
    return [quartercar_argv(c) for b in tour for c in shell_commands(b.text)]


def test_the_readme_has_a_quick_tour_of_the_three_flows():
    commands = [argv[0] for argv in _readme_tour()]
    assert {"compare-tire", "run", "view", "validate-rig", "reproduce"} <= set(commands)


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_the_readmes_quick_tour_runs(tmp_path, monkeypatch, quick_out):
    """Every command of the README's quick tour, as written, in a scratch folder (logs/...
    paths land under it); each exits 0 and writes what the README shows.

    The tour's ``reproduce --quick`` is the session's :func:`quick_out` run (tests/conftest.py:
    the same study, into a fresh folder, checked by tests/test_reproduction.py); here its
    folder starts as a copy of that one, so the command resumes it and must rewrite the same
    results instead of running the quick study a second time."""
    monkeypatch.chdir(tmp_path)
    tour = _readme_tour()
    (reproduce,) = [argv for argv in tour if argv[0] == "reproduce"]
    assert "--quick" in reproduce
    reproduce_out = tmp_path / reproduce[reproduce.index("--out") + 1]
    shutil.copytree(quick_out, reproduce_out)
    for argv in tour:
        assert cli.main(argv) == 0, argv
    assert (reproduce_out / "results.csv").read_bytes() == (quick_out / "results.csv").read_bytes()
    assert (tmp_path / "logs" / "tour-tires" / "history-lqr-10mps.png").stat().st_size > 10_000
    assert (tmp_path / "logs" / "demo.png").stat().st_size > 10_000
    assert {"VALIDATION.md", "rig.toml", "envelope.png"} <= {p.name for p in (tmp_path / "logs" / "tour-rig").iterdir()}
    assert (tmp_path / "logs" / "tour-reproduce" / "claims.csv").is_file()


def _toml_blocks(page: str) -> list[Block]:
    return [b for b in of("toml") if b.page.name == page]


def test_the_commands_pages_study_files_load(tmp_path):
    from quartercar_mj.studies.toml import study_from_toml

    study_block, grid_block = _toml_blocks("commands.md")
    assert grid_block.text.startswith("[grid]")
    path = tmp_path / "study.toml"
    path.write_text(study_block.text)
    study = study_from_toml(path)
    assert study.name == "soft-springs" and [v.label for v in study.variants] == ["passive", "lqr q=1e7"]
    path.write_text(study_block.text.replace("seed = 0  ", "# seed = 0") + "\n" + grid_block.text)
    gridded = study_from_toml(path)
    assert gridded.n_runs > study.n_runs


def test_the_rig_pages_sizing_plan_loads(tmp_path):
    from quartercar_mj.rig.toml import load_sizing_toml

    (block,) = _toml_blocks("rig.md")
    path = tmp_path / "plan.toml"
    path.write_text(block.text)
    fields = load_sizing_toml(path)
    assert fields["vehicles"] == ("light",) and fields["margin"] == 0.25


def test_every_figure_in_docs_is_made_by_docs_figures_py(monkeypatch):
    """No hand-made picture: each PNG of docs/ is the output of a command in docs/figures.py."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("docs_figures", ROOT / "docs" / "figures.py")
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, "docs_figures", module)
    spec.loader.exec_module(module)
    assert {f.name for f in module.FIGURES} == {p.name for p in (ROOT / "docs").glob("*.png")}
    linked = {m for page in PAGES for m in re.findall(r"\]\((?:docs/)?([\w.-]+\.png)\)", page.read_text())}
    assert linked <= {f.name for f in module.FIGURES}


BENCH_EXAMPLES = sorted((ROOT / "docs" / "examples").glob("bench_*.py"))
# What each example of the bench prints when it works (docs/bench.md links them).
BENCH_SIGNS = {
    "bench_frequency_response.py": "of the analytic response",
    "bench_random_road.py": "over 3 seeds",
    "bench_trade_off.py": "0 runs done, 0 failed, 12 skipped",
    "bench_reference_laws.py": "hybrid force - its formula",
    "bench_lqg_noise.py": "lqr (true state)",
    "bench_actuator_bandwidth.py": "2 Hz: chassis acc RMS",
    "bench_semi_active.py": "damper power F v",
}


def test_every_bench_capability_has_an_example():
    assert {p.name for p in BENCH_EXAMPLES} == set(BENCH_SIGNS)
    page = (ROOT / "docs" / "bench.md").read_text()
    assert all(f"examples/{name}" in page for name in BENCH_SIGNS)


# These four are run by a test of their own that checks their numbers (below).
CHECKED = {"bench_reference_laws.py", "bench_lqg_noise.py", "bench_actuator_bandwidth.py", "bench_semi_active.py"}
UNCHECKED = [p for p in BENCH_EXAMPLES if p.name not in CHECKED]


@pytest.mark.parametrize("path", UNCHECKED, ids=[p.name for p in UNCHECKED])
def test_bench_examples_run(path: Path, tmp_path, monkeypatch, capsys):
    import runpy

    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(path), run_name="__main__")
    assert BENCH_SIGNS[path.name] in capsys.readouterr().out


def _rk4_lag_bound(bandwidth_Hz: float, physics_dt_s: float) -> float:
    """RK4 on ``da/dt = (u - a) / tau`` with ``u`` held: each step multiplies ``a - u`` by the
    Taylor polynomial ``g(x)`` of ``exp(-x)``, ``x = h / tau``, instead of ``exp(-x)``; the
    error so made each step (at most ``|exp(-x) - g(x)|`` of ``|u - a|``) decays by ``g``
    after, so the accumulated error is at most ``|exp(-x) - g(x)| / (1 - g(x))`` of
    ``max |u - a| <= max |u| + max |a|``."""
    import math

    x = physics_dt_s * 2 * math.pi * bandwidth_Hz
    g = 1 - x + x**2 / 2 - x**3 / 6 + x**4 / 24
    return abs(math.exp(-x) - g) / (1 - g)


def _run_example(name: str, tmp_path, monkeypatch, capsys) -> str:
    import runpy

    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(ROOT / "docs" / "examples" / name), run_name="__main__")
    return capsys.readouterr().out


def test_reference_laws_example_forces_are_their_formulas(tmp_path, monkeypatch, capsys):
    out = _run_example("bench_reference_laws.py", tmp_path, monkeypatch, capsys)
    assert BENCH_SIGNS["bench_reference_laws.py"] in out
    gaps = dict(re.findall(r"(\w+) force - its formula: max \|difference\| (\S+) N", out))
    assert set(gaps) == {"skyhook", "groundhook", "hybrid"}
    assert all(float(g) < 1e-9 for g in gaps.values()), gaps  # the law, tick by tick
    rows = {m[0]: [float(v) for v in m[1:]] for m in re.findall(r"^(\w+) +" + r" +([\d.]+) / +([\d.]+)" * 3, out, re.M)}
    assert set(rows) == {"passive", "skyhook", "groundhook", "hybrid", "lqg"}
    # Karnopp's skyhook damps the body below passive; groundhook's default gain (the
    # least tire load) brings the tire load under passive's, by covariance and in MuJoCo.
    assert rows["skyhook"][0] < rows["passive"][0] and rows["skyhook"][1] < rows["passive"][1]
    assert rows["groundhook"][4] < rows["passive"][4] and rows["groundhook"][5] < rows["passive"][5]


def test_lqg_noise_example_estimate_error_is_bounded_by_the_filter(tmp_path, monkeypatch, capsys):
    out = _run_example("bench_lqg_noise.py", tmp_path, monkeypatch, capsys)
    assert BENCH_SIGNS["bench_lqg_noise.py"] in out
    rows = re.findall(r"^(susp_defl_m|zd_s_mps|tire_defl_m|zd_u_mps) +(\S+) +(\S+) +(\S+) +(\S+)$", out, re.M)
    assert len(rows) == 4
    for name, state_rms, err_rms, filter_std, err_max in rows:
        state_rms, err_rms, filter_std, err_max = map(float, (state_rms, err_rms, filter_std, err_max))
        # The Kalman filter's posterior standard deviation predicts the error; the road is
        # not the filter's white road rate, so within a factor 2, and well below the state.
        assert 0.5 * filter_std < err_rms < 2.0 * filter_std, (name, err_rms, filter_std)
        assert err_rms < 0.5 * state_rms and err_max < 6 * err_rms, name


def test_actuator_bandwidth_example_force_is_the_first_order_lag(tmp_path, monkeypatch, capsys):
    out = _run_example("bench_actuator_bandwidth.py", tmp_path, monkeypatch, capsys)
    assert BENCH_SIGNS["bench_actuator_bandwidth.py"] in out
    lags = re.findall(
        r"([\d.]+) Hz: chassis acc RMS ([\d.]+) .* max (\S+) of the peaks' sum \(physics step (\S+) s\)", out
    )
    assert [float(f) for f, *_ in lags] == [20.0, 5.0, 2.0]
    for f, _acc, gap, h in lags:
        assert float(gap) <= _rk4_lag_bound(float(f), float(h)), (f, gap)
    ideal = float(re.search(r"ideal: chassis acc RMS ([\d.]+)", out).group(1))
    # A slower actuator is a worse skyhook: the body's acceleration grows as the lag does.
    assert ideal < float(lags[0][1]) < float(lags[1][1]) < float(lags[2][1])


def test_semi_active_example_damper_never_puts_power_in(tmp_path, monkeypatch, capsys):
    out = _run_example("bench_semi_active.py", tmp_path, monkeypatch, capsys)
    assert BENCH_SIGNS["bench_semi_active.py"] in out
    m = re.search(r"damper power F v: max (\S+) W, min (\S+) W over (\d+) ticks; request delivered in (\d+) %", out)
    assert m is not None
    assert float(m.group(1)) <= 0.0 < -float(m.group(2))  # dissipates, and did work
    assert 0 < int(m.group(4)) < 100  # the clip acted: skyhook asks for power at times
