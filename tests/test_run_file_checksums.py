"""A run file with damaged bytes is refused, naming the damaged dataset, by the reader, the plots and the
replay (every dataset carries HDF5 Fletcher-32 checksums)."""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest
from _cli_process import files_under, run_cli
from _synthetic_run import make_synthetic_run

from uvms_wbc.sim.recorder import RunFileError, load_run


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    return make_synthetic_run(tmp_path_factory.mktemp("good") / "run", duration=3.0)


def _flip(path, dataset: str, count: int = 8) -> None:
    """Invert ``count`` bytes in the middle of the first stored chunk of ``dataset``."""
    with h5py.File(path, "r") as f:
        info = f[dataset].id.get_chunk_info(0)
    with open(path, "r+b") as fh:
        fh.seek(info.byte_offset + info.size // 2)
        data = fh.read(count)
        fh.seek(info.byte_offset + info.size // 2)
        fh.write(bytes(b ^ 0xFF for b in data))


def test_every_dataset_carries_a_checksum(good_run):
    with h5py.File(good_run / "run.h5", "r") as f:
        assert all(f[name].fletcher32 for name in f)
    assert np.isfinite(load_run(good_run)["q"]).all()


def test_flipped_bytes_are_refused_naming_the_dataset(good_run, tmp_path):
    damaged = tmp_path / "damaged"
    shutil.copytree(good_run, damaged)
    _flip(damaged / "run.h5", "q")
    with pytest.raises(RunFileError, match=r"dataset 'q' is damaged \(checksum mismatch\)"):
        load_run(damaged)
    before = files_under(tmp_path)
    for args in (("plot", str(damaged)), ("replay", str(damaged), "--no-serve")):
        done = run_cli(*args, cwd=tmp_path)
        assert done.returncode == 2, done.stderr
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "dataset 'q' is damaged" in lines[0] and "Traceback" not in done.stderr
    assert files_under(tmp_path) == before          # no figure, no replay of a damaged run
