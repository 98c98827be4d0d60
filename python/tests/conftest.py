# Shared fixtures of the Python tests (run by ctest: "python: ..." tests). Without a Vulkan
# device the device tests are skipped, unless CI=true, where that fails them.
import os
import pathlib
import subprocess

import pytest

import semsuper

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]
TEST_DATA = SOURCE_DIR / "tests" / "data"


def semsuper_exe():
    exe = os.environ.get("SEMSUPER")
    if not exe:
        pytest.skip("SEMSUPER (the semsuper executable) is not set")
    return exe


def run_cli(*args, check=True):
    """Runs the semsuper command line; returns the completed process."""
    p = subprocess.run([semsuper_exe(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"semsuper {' '.join(map(str, args))}: exit {p.returncode}\n"
                             f"{p.stdout}\n{p.stderr}")
    return p


_no_device = []


@pytest.fixture(scope="session")
def device():
    try:
        return semsuper.default_device()
    except semsuper.NoDeviceError as e:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and no Vulkan device: {e}")
        _no_device.append(str(e))
        pytest.skip(f"no Vulkan device: {e}")


def pytest_sessionfinish(session, exitstatus):
    # Without a device the device tests were skipped: ctest reports the run as skipped (77).
    if _no_device and exitstatus == 0:
        session.exitstatus = 77


@pytest.fixture(scope="session")
def tiny(tmp_path_factory):
    """The tiny preset, 6 frames, noisy segmentation, written by semsuper.synth."""
    out = tmp_path_factory.mktemp("tiny") / "data"
    semsuper.synth("tiny", out=out, segmentation="noisy", frames=6)
    return out


@pytest.fixture(scope="session")
def cli_run(tiny, tmp_path_factory, device):
    """`semsuper track` on the tiny data with one parameter set."""
    out = tmp_path_factory.mktemp("cli") / "run"
    run_cli("track", tiny, "--out", out, "--set", "solver.arap_weight=5")
    return out


@pytest.fixture(scope="session")
def py_run(tiny, device):
    """The same run from Python."""
    return semsuper.track_dataset(tiny, params={"solver.arap_weight": 5}, device=device)
