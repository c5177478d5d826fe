"""Helpers the integration tests import: repository paths and the real Hydra config, composed for tests.

(Tests import from here, not from `conftest`: with several conftest.py files in the tree, `import conftest`
resolves to whichever one pytest loaded first.)
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONF = REPO / "conf"
# Real files whose licences allow a copy (TUM RGB-D, CC BY 4.0; evo's test trajectories, GPL-3.0), with their
# sources in tests/data/README.md, so that a user's clone runs the checks that read them.
TEST_DATA = REPO / "tests" / "data"
# The rest of the project's reference data (Sintel, SPyNet weights, M3DGR, DSO): only on the project's machines.
SHARED_REAL = REPO.parent / "shared" / "data" / "real"


def real_data(*parts: str) -> Path:
    """A real reference file: from tests/data, else from ../shared/data/real; the test skips when neither has it."""
    import pytest

    for root in (TEST_DATA, SHARED_REAL):
        path = root.joinpath(*parts)
        if path.exists():
            return path
    pytest.skip(f"{'/'.join(parts)} absent from tests/data and ../shared (the shared data is only on the "
                f"project's machines)")


def compose_config(overrides: list[str] | None = None, tmp: Path | None = None):
    """The real run config from conf/, with `overrides`; records go to `tmp` when given."""
    from hydra import compose, initialize_config_dir

    overrides = list(overrides or [])
    if tmp is not None:
        overrides.append(f"records_dir={tmp / 'records'}")
    with initialize_config_dir(config_dir=str(CONF), version_base="1.3"):
        return compose("config", overrides=overrides)

