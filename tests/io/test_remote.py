"""Staging a survey folder given as a URI (pyarrow's file systems; file:// here, S3 in
tests/cli/test_object_storage.py)."""

from __future__ import annotations

import os

import pytest

from signhunter.errors import InputError
from signhunter.io import remote


def _tree(root):
    (root / "seg_000" / "JPEGImages").mkdir(parents=True)
    (root / "seg_000" / "JPEGImages" / "000000.jpg").write_bytes(b"\xff\xd8" + b"x" * 1000)
    (root / "seg_000" / "Annotations").mkdir()
    (root / "seg_000" / "Annotations" / "000000.xml").write_text("<annotation/>")
    (root / "README").write_text("a survey")
    return root


def test_uris_are_told_from_local_paths_and_shown_without_their_query():
    assert remote.is_uri("s3://bucket/survey")
    assert remote.is_uri("file:///tmp/x") and remote.is_uri("gs://b/k")
    assert not remote.is_uri("/data/survey") and not remote.is_uri("survey/seg_000")
    assert not remote.is_uri("C:/survey")  # one slash: a path
    uri = "s3://b/survey?endpoint_override=host:9000&scheme=http"
    assert remote.shown(uri) == "s3://b/survey"


def test_the_staged_folder_keeps_the_uris_last_name_under_a_key_of_the_uri(tmp_path):
    a = remote.staged_path("s3://b/2025/seg_000/", tmp_path)
    assert a.name == "seg_000" and a.parent.parent == tmp_path
    assert remote.staged_path("s3://b/2025/seg_000?scheme=http", tmp_path) == a  # query ignored
    assert remote.staged_path("s3://b/2024/seg_000", tmp_path).parent != a.parent


def test_staging_copies_every_file_then_only_what_changed(tmp_path):
    src = _tree(tmp_path / "survey")
    uri = f"file://{src}"
    first = remote.stage(uri, tmp_path / "stage")
    assert (first.files, first.copied, first.kept) == (3, 3, 0)
    assert first.bytes_copied == 1002 + len("<annotation/>") + len("a survey")
    dst = first.folder
    assert dst.name == "survey"
    jpg = dst / "seg_000" / "JPEGImages" / "000000.jpg"
    assert jpg.read_bytes() == (src / "seg_000" / "JPEGImages" / "000000.jpg").read_bytes()
    assert (
        jpg.stat().st_mtime_ns == (src / "seg_000" / "JPEGImages" / "000000.jpg").stat().st_mtime_ns
    )
    again = remote.stage(uri, tmp_path / "stage")
    assert (again.copied, again.kept, again.bytes_copied) == (0, 3, 0)
    (src / "README").write_text("a survey, corrected")
    later = os.stat(src / "README").st_mtime_ns + 10**9
    os.utime(src / "README", ns=(later, later))
    third = remote.stage(uri, tmp_path / "stage")
    assert (third.copied, third.kept) == (1, 2)
    assert (dst / "README").read_text() == "a survey, corrected"
    assert not [p for p in dst.rglob("*") if p.name.endswith(".part")]  # no partial copy left


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda t: f"file://{t}/nothing-here", "no such folder"),
        (lambda t: f"file://{t}/survey/README", "is a file, not a survey folder"),
        (lambda t: f"file://{t}/empty", "holds no file"),
        (lambda t: "nosuchscheme://bucket/survey", "cannot open it"),
    ],
)
def test_a_uri_that_is_not_a_survey_folder_is_one_line(tmp_path, make, message):
    _tree(tmp_path / "survey")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match=message) as err:
        remote.stage(make(tmp_path), tmp_path / "stage")
    assert "\n" not in str(err.value)
