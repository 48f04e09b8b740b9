#!/usr/bin/env python3
"""Fails when Cargo.lock and python/Cargo.lock pin a shared crate differently.

The Python package builds in its own Cargo workspace (python/Cargo.lock),
but its reproducibility stamp names the crate versions read from the root
Cargo.lock (commands/build.rs). Every version python/ builds of a crate the
root workspace also uses must be one the root lock pins, or the stamp
would name versions the package was not built with. (The root lock holds
more: the CLI's and the tests' own dependencies.)
.ci/run runs this; fix a mismatch with `cargo update -p NAME --precise V`
in the workspace that lags.
"""
import sys
import tomllib
from pathlib import Path

root = Path(__file__).resolve().parent.parent


def versions(lock: Path) -> dict[str, set[str]]:
    out: dict[str, set[str]] = {}
    for p in tomllib.loads(lock.read_text())["package"]:
        out.setdefault(p["name"], set()).add(p["version"])
    return out


main = versions(root / "Cargo.lock")
python = versions(root / "python" / "Cargo.lock")
differ = sorted(n for n in main.keys() & python.keys() if not python[n] <= main[n])
if differ:
    shown = ", ".join(
        f"{n} ({'/'.join(sorted(main[n]))} vs {'/'.join(sorted(python[n]))})" for n in differ[:10]
    )
    more = f" and {len(differ) - 10} more" if len(differ) > 10 else ""
    print(f"check-lockfiles: Cargo.lock and python/Cargo.lock differ on {shown}{more}", file=sys.stderr)
    sys.exit(1)
shared = len(main.keys() & python.keys())
print(f"check-lockfiles: python/ builds the root lock's versions of the {shared} crates both use")
