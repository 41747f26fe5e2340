"""requirements.lock (docker/lock.sh; what the Dockerfile installs) covers pyproject.toml: every
runtime dependency and the build backend is pinned there, at a version its specifier in
pyproject accepts, with hashes.
A dependency added to or tightened in pyproject without `docker/lock.sh` fails here."""

from __future__ import annotations

import re
import tomllib

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

from tests.backends import REPO_ROOT

# "name==version ; marker \" then "--hash=sha256:..." lines (uv pip compile --generate-hashes).
_PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==([^\s;\\]+)")


def _locked() -> dict[str, tuple[str, int]]:
    """Canonical name -> (pinned version, number of hashes) for each entry of the lock."""
    entries: dict[str, tuple[str, int]] = {}
    current = None
    for line in (REPO_ROOT / "requirements.lock").read_text().splitlines():
        pin = _PIN.match(line)
        if pin:
            current = canonicalize_name(pin[1])
            entries[current] = (pin[2], 0)
        elif current is not None and line.strip().startswith("--hash=sha256:"):
            version, hashes = entries[current]
            entries[current] = (version, hashes + 1)
    return entries


def _runtime_requirements() -> list[Requirement]:
    """The project's dependencies and its build backend (the image installs with no isolation)."""
    pyproject = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text())
    specs = pyproject["project"]["dependencies"] + pyproject["build-system"]["requires"]
    return [Requirement(spec) for spec in specs]


def test_every_runtime_dependency_is_locked_at_an_accepted_version() -> None:
    locked = _locked()
    problems = []
    for requirement in _runtime_requirements():
        name = canonicalize_name(requirement.name)
        if name not in locked:
            problems.append(f"{requirement.name} is not in requirements.lock")
        elif not requirement.specifier.contains(locked[name][0], prereleases=True):
            problems.append(f"{requirement} but the lock pins {locked[name][0]}")
    assert not problems, "run docker/lock.sh: " + "; ".join(problems)


def test_extras_of_dependencies_are_locked() -> None:
    # psycopg[binary] and dramatiq[redis] pull packages of other names: the lock has them too.
    locked = _locked()
    assert {"psycopg-binary", "redis"} <= locked.keys()


def test_every_locked_package_has_hashes() -> None:
    # The Dockerfile installs with --require-hashes: an entry without one fails the build.
    unhashed = [name for name, (_version, hashes) in _locked().items() if hashes == 0]
    assert _locked() and not unhashed
