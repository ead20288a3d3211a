"""constraints.txt: exact pins of everything `pip install -e '.[test,docs]'` installs, within
the bounds `pyproject.toml` declares (the README's commands and CI install with it)."""

from __future__ import annotations

import re
import tomllib
from importlib import metadata

import pytest
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

from helpers import REPO_ROOT

CONSTRAINTS = (REPO_ROOT / "constraints.txt").read_text(encoding="utf-8")
PROJECT = tomllib.loads((REPO_ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
EXTRAS = ("test", "docs")
REQUIREMENTS = [Requirement(r) for r in (*PROJECT["dependencies"],
                                         *(r for e in EXTRAS
                                           for r in PROJECT["optional-dependencies"][e]))]
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)$")


def _pins() -> dict[str, Version]:
    lines = [ln for ln in CONSTRAINTS.splitlines() if ln.strip() and not ln.startswith("#")]
    pins: dict[str, Version] = {}
    for line in lines:
        match = PIN.match(line)
        assert match, f"constraints.txt: not a `name==version` pin: {line!r}"
        name = canonicalize_name(match[1])
        assert name not in pins, f"constraints.txt pins {name} twice"
        pins[name] = Version(match[2])
    return pins


def _closure(name: str, extras: frozenset[str]) -> set[str]:
    """Canonical names of the distributions ``name[extras]`` needs here, transitively."""
    seen: set[tuple[str, frozenset[str]]] = set()
    todo = [(name, extras)]
    names: set[str] = set()
    while todo:
        dist, wanted = todo.pop()
        key = (canonicalize_name(dist), wanted)
        if key in seen:
            continue
        seen.add(key)
        names.add(key[0])
        for text in metadata.requires(dist) or []:
            req = Requirement(text)
            if req.marker is None or any(req.marker.evaluate({"extra": e})
                                         for e in (wanted or {""})):
                todo.append((req.name, frozenset(req.extras)))
    return names - {canonicalize_name(name)}


def test_the_header_says_how_to_regenerate_it():
    assert CONSTRAINTS.startswith("#")
    assert "tools/update_constraints.sh" in CONSTRAINTS.split("\n\n")[0]
    assert (REPO_ROOT / "tools" / "update_constraints.sh").is_file()


def test_every_requirement_is_pinned_to_a_version_its_bound_admits():
    pins = _pins()
    for req in REQUIREMENTS:
        name = canonicalize_name(req.name)
        assert name in pins, f"{req} is not pinned in constraints.txt"
        assert req.specifier.contains(pins[name], prereleases=True), \
            f"constraints.txt pins {name}=={pins[name]}, outside pyproject's {req}"


def _installed(name: str) -> bool:
    try:
        metadata.version(name)
    except metadata.PackageNotFoundError:
        return False
    return True


def test_the_installed_closure_is_exactly_the_pinned_set():
    """Every package installed for the extras is pinned as installed; with the docs extra
    installed too, nothing else is pinned (the README's test command installs only ``test``)."""
    pins = _pins()
    extras = {e for e in EXTRAS
              if all(_installed(Requirement(r).name)
                     for r in PROJECT["optional-dependencies"][e])}
    assert "test" in extras
    needed = _closure("brake_campaign", frozenset(extras))
    installed = {n: Version(metadata.version(n)) for n in needed}
    moved = sorted(f"{n}=={v}" for n, v in installed.items() if n in pins and pins[n] != v)
    if moved:  # the newest-versions check of CI, or an environment made by hand
        pytest.skip(f"not installed with -c constraints.txt: {len(moved)} packages differ "
                    f"from their pins, e.g. {moved[0]}")
    assert needed <= pins.keys(), f"installed but not pinned: {sorted(needed - pins.keys())}"
    if extras == set(EXTRAS):
        assert pins.keys() <= needed, f"pinned but not needed: {sorted(pins.keys() - needed)}"
