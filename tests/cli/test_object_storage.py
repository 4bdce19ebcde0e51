"""A survey on S3 as a user would give it: ``signhunter detect s3://bucket/survey?...`` against
an S3 server on loopback (moto's, speaking the S3 protocol over HTTP to pyarrow's own S3
client), with the same table as the local folder."""

from __future__ import annotations

import pandas as pd
import pytest
from cli_helpers import detect
from typer.testing import CliRunner

from signhunter.cli.app import build_app

moto_server = pytest.importorskip("moto.server")


@pytest.fixture(scope="module")
def s3(tmp_path_factory):
    """``(uri of the survey, the local survey)``: a two-segment world uploaded to a bucket."""
    import os

    import detect_world as world_mod
    import pyarrow.fs as pafs

    env = {
        "AWS_ACCESS_KEY_ID": "test",
        "AWS_SECRET_ACCESS_KEY": "test",
        "AWS_EC2_METADATA_DISABLED": "true",
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    import logging

    logging.getLogger("werkzeug").disabled = True  # the server's request log, not ours
    server = moto_server.ThreadedMotoServer(ip_address="127.0.0.1", port=0, verbose=False)
    server.start()
    try:
        host, port = server.get_host_and_port()
        query = f"endpoint_override={host}:{port}&scheme=http&region=us-east-1"
        root = tmp_path_factory.mktemp("s3") / "survey"
        root.mkdir()
        world_mod.write_world(root, n_segments=2, n_frames=2)
        fs, _ = pafs.FileSystem.from_uri(f"s3://signs/?{query}&allow_bucket_creation=true")
        fs.create_dir("signs")
        pafs.copy_files(str(root), "signs/2025/survey", destination_filesystem=fs)
        yield f"s3://signs/2025/survey?{query}", root
    finally:
        server.stop()
        logging.getLogger("werkzeug").disabled = False
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def test_detect_reads_a_survey_on_s3_as_its_local_copy(s3, tmp_path):
    from signhunter.detect.weights import default_model_dir

    uri, local = s3
    model = default_model_dir()
    stage = tmp_path / "stage"
    low = ("--score-threshold", "0.02")  # some boxes on these plain frames, to compare
    r = detect(uri, tmp_path / "remote.parquet", model, "--stage-dir", stage, *low)
    assert r.exit_code == 0, r.output
    assert "staged s3://signs/2025/survey ->" in r.output and "8 copied" in r.output
    assert "endpoint_override" not in r.output  # the query (it may hold keys) is never shown
    assert detect(local, tmp_path / "local.parquet", model, *low).exit_code == 0
    remote_t = pd.read_parquet(tmp_path / "remote.parquet")
    local_t = pd.read_parquet(tmp_path / "local.parquet")
    assert len(local_t) and set(remote_t["segment"]) == set(local_t["segment"])
    pd.testing.assert_frame_equal(remote_t, local_t)

    again = detect(uri, tmp_path / "again.parquet", model, "--stage-dir", stage, *low)
    assert again.exit_code == 0 and "0 copied (0.0 MB), 8 unchanged" in again.output


def test_a_bucket_path_that_is_not_there_is_one_line(s3, tmp_path):
    uri, _ = s3
    missing = uri.replace("2025/survey", "2026/survey")
    r = CliRunner().invoke(
        build_app(),
        ["detect", missing, "-o", str(tmp_path / "d.parquet"), "--stage-dir", str(tmp_path / "st")],
    )
    assert r.exit_code != 0
    assert "s3://signs/2026/survey" in r.output and "no such folder" in r.output
    assert len(r.output.strip().splitlines()) == 1
