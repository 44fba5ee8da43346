#!/usr/bin/env python3
"""The MSRV that Cargo.toml declares (`rust-version`) must be at least every dependency's that
this platform builds (from `cargo metadata --filter-platform`, Cargo.lock's versions), and
clippy's `incompatible_msrv` lint (on in `cargo clippy -D warnings`) checks the crate's own
use of the standard library against it. Only one toolchain is installed here, so the crate
is not compiled with the MSRV itself; this is the check that can run."""

import json
import subprocess
import sys

host = next(
    l.split()[1]
    for l in subprocess.run(["rustc", "-vV"], capture_output=True, text=True, check=True).stdout.splitlines()
    if l.startswith("host:")
)
meta = json.loads(
    subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--filter-platform", host],
        capture_output=True, text=True, check=True,
    ).stdout
)
ids = {n["id"] for n in meta["resolve"]["nodes"]}
ver = lambda v: tuple((list(map(int, v.split("."))) + [0, 0])[:3])
ours = next(p for p in meta["packages"] if p["name"] == "codim")
declared = ver(ours["rust_version"])
needs = sorted(
    ((ver(p["rust_version"]), p["name"], p["version"]) for p in meta["packages"]
     if p["id"] in ids and p.get("rust_version") and p["name"] != "codim"),
    reverse=True,
)
top = needs[0]
too_new = [n for n in needs if n[0] > declared]
for v, name, version in too_new:
    print(f"{name} {version} needs Rust {'.'.join(map(str, v))}, above the declared {ours['rust_version']}")
if too_new:
    sys.exit(1)
print(f"rust-version {ours['rust_version']}: every dependency built for {host} accepts it "
      f"(the highest: {top[1]} {top[2]} at {'.'.join(map(str, top[0]))})")
