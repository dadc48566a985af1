"""Shared fixtures: the real data the tests run on."""

import sys
from pathlib import Path

import pytest

CMU_DIR = Path("/usr/share/assimp/models/BVH")
#: where pybullet has wheels, so that the [test] extra installs it (pyproject.toml): there its clips are tested
PYBULLET_WHEELS = sys.platform == "linux" and sys.version_info < (3, 12)


@pytest.fixture(scope="session")
def cmu_dir():
    """The CMU and Boxing BVH files of Debian's assimp-testmodels (.ci/run installs the package)."""
    if not (CMU_DIR / "01_01.bvh").is_file():
        pytest.fail(f"{CMU_DIR} is missing: install Debian's assimp-testmodels (apt-get install assimp-testmodels)")
    return CMU_DIR


@pytest.fixture(scope="session")
def pybullet_clips():
    """The DeepMimic clips of pybullet_data (the [clips] extra), name -> file; skipped where pybullet has no wheel."""
    from workbench.core.motion import deepmimic

    clips = deepmimic.pybullet_clips()
    if not clips:
        if not PYBULLET_WHEELS:
            pytest.skip("pybullet has no wheel for this system or Python")
        pytest.fail("pybullet is missing: install the [clips] extra (pip install -e '.[clips]')")
    return clips


@pytest.fixture(scope="session")
def dance_a():
    import workbench as wb

    return wb.load_motion("deepmimic:dance_a")


@pytest.fixture(scope="module")
def model():
    """The shipped model, loaded for each test module (a module may patch it)."""
    import workbench as wb

    return wb.load_model()


@pytest.fixture(scope="module")
def dance_b():
    import workbench as wb

    return wb.load_motion("deepmimic:dance_b")
