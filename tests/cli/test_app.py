"""The command list of ``signhunter --help``: one short line a command, the rest in its own help."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

from signhunter.cli.app import build_app, reflowed, summary_line


def test_summary_line_is_the_first_sentence_on_one_line():
    doc = (
        "Write an HTML report of a run: end-to-end counts, the GPS error\n"
        "    distribution and a map.\n\n    More."
    )
    assert summary_line(doc) == "Write an HTML report of a run"
    assert summary_line("Condense each track\n    into one sign. Then more.") == (
        "Condense each track into one sign"
    )
    assert summary_line(None) == ""


def test_reflowed_joins_hard_wraps_and_keeps_paragraphs_and_lists():
    doc = (
        "Score predicted signs.\n\n    Matching is one-to-one: the most pairs, then\n"
        "    the least distance.\n\n    - first item\n      goes on\n    - second\n"
        "        an indented example"
    )
    assert reflowed(doc) == (
        "Score predicted signs.\n\nMatching is one-to-one: the most pairs, then the least "
        "distance.\n\n- first item goes on\n- second\n    an indented example"
    )


def test_a_command_help_has_no_line_break_mid_sentence():
    out = CliRunner().invoke(build_app(), ["evaluate", "--help"], env={"COLUMNS": "200"}).output
    assert "the most pairs within the radius, then the least total Haversine distance" in out


def _commands(app):
    yield from app.registered_commands
    for group in app.registered_groups:
        yield from _commands(group.typer_instance)


def test_every_command_has_a_one_line_summary():
    infos = list(_commands(build_app()))
    assert len(infos) >= 16  # 11 commands + evaluate-detector + 5 trainers, less nothing
    for info in infos:
        assert info.short_help and "\n" not in info.short_help, info.name
        assert len(info.short_help) <= 80, (info.name, info.short_help)


@pytest.mark.parametrize("width", ["80", "120"])
def test_help_lists_each_command_beside_its_summary(width):
    app = build_app()
    out = CliRunner().invoke(app, ["--help"], env={"COLUMNS": width}).output
    lines = out.splitlines()
    for info in app.registered_commands:
        line = next(line for line in lines if line.strip("│ ").startswith(info.name + " "))
        assert info.short_help.split()[0] in line, (info.name, line)


@pytest.mark.parametrize(
    ("argv", "names"),
    [
        (["condense", "--method", "kalman", "t.parquet"], "foi, mrf, triangulation, weighted"),
        (["track", "--method", "sort", "d.parquet"], "geometric, iou, learned"),
        (["run", "data", "-o", "out", "--sign-filter", "all"], "confidence, count, none"),
    ],
)
def test_a_name_option_refuses_an_unknown_name_with_the_registry(argv, names):
    r = CliRunner().invoke(build_app(), argv, env={"COLUMNS": "200"})
    assert r.exit_code == 2  # a usage error, before any file is opened
    assert f"expected one of {names}" in r.output  # sorted, as every name lookup says


def test_name_option_help_lists_the_registry():
    from signhunter.condense.methods import condenser_names

    out = CliRunner().invoke(build_app(), ["condense", "--help"], env={"COLUMNS": "200"}).output
    assert ", ".join(condenser_names()[:-1]) + " or " + condenser_names()[-1] in out


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        (["detect", "x", "--threads", "-3"], "--threads -3: expected a count of CPU threads"),
        (["run", "x", "-o", "y", "--threads", "-1"], "--threads -1: expected a count"),
        (["detect", "x", "--device", "tpu"], "--device 'tpu': expected cpu, cuda or cuda:N"),
        (["train", "detector", "x", "--out", "y", "--device", "cuda:x"], "expected cpu, cuda"),
    ],
)
def test_bad_threads_and_devices_are_one_line_before_any_work(argv, says):
    r = CliRunner().invoke(build_app(), argv, env={"COLUMNS": "200"})
    assert r.exit_code == 2 and says in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1


def test_a_gpu_asked_for_where_there_is_none_is_one_line():
    import torch

    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA GPU")
    r = CliRunner().invoke(build_app(), ["detect", "x", "--device", "cuda"])
    assert r.exit_code == 2 and "torch sees no CUDA GPU" in r.output and "Traceback" not in r.output


def test_an_error_message_is_printed_as_written_not_as_markup(tmp_path):
    """A path with brackets (rich's markup) keeps them in the one red line."""
    missing = tmp_path / "survey [draft]" / "seg[old]"
    r = CliRunner().invoke(build_app(), ["inspect", str(missing)])
    assert r.exit_code != 0
    assert "seg[old]" in r.output and "survey [draft]" in r.output, r.output
