"""Drop what the GPU machine never imports from the wheels in .whl/, so that the tree, .whl and a
kept run's resume pack fit the 64 MiB a device call carries.

mujoco-mjx's wheel is 6.9 MB compressed, 6.2 MB of it `mujoco/mjx/test_data/` (the meshes and
textures of MJX's own tests: barkour, shadow hand, humanoid), which nothing outside MJX's test
files reads. mujoco-core's 9.7 MB hold 1.4 MB that no training, eval or bench call imports: the
reStructuredText docs, the C headers, the test data and tests, the system-identification
package and the interactive viewer's extension (`mujoco.viewer`, which needs a display the GPU
machine has not; the offscreen renderer stays). Each wheel is rewritten in place without those
files and with its RECORD updated (so pip installs it as any wheel); a wheel already slimmed is
left alone.

    python experiments/gpu/slim_wheels.py            # after ../shared/tools/gpu-wheels
    python experiments/gpu/slim_wheels.py --check    # say what would go, change nothing
"""

from __future__ import annotations

import argparse
import fnmatch
import sys
import zipfile
from pathlib import Path

WHEEL_DIR = Path(".whl")
# wheel name prefix -> the members inside it never imported at run time: a path prefix, or a
# pattern with a wildcard (fnmatch: `*` crosses folders)
DROP = {
    "mujoco_mjx-": ("mujoco/mjx/test_data/",),
    "mujoco_core-": ("mujoco/doc/", "mujoco/include/", "mujoco/testdata/", "mujoco/sysid/",
                     "mujoco/_simulate.", "mujoco/*_test.py"),
}


def dropped(names: list[str], patterns: tuple[str, ...]) -> list[str]:
    """The members of a wheel (its `names`) under one of `patterns`' prefixes, or matching one
    of its wildcard patterns."""
    prefixes = tuple(p for p in patterns if "*" not in p)
    globs = [p for p in patterns if "*" in p]
    return [n for n in names if n.startswith(prefixes) or any(fnmatch.fnmatchcase(n, g) for g in globs)]


def slim_record(record: str, gone: set[str]) -> str:
    """A wheel's RECORD (csv lines path,hash,size) without the lines of the files in `gone`."""
    keep = [line for line in record.splitlines() if line.split(",", 1)[0] not in gone]
    return "\n".join(keep) + "\n"


def slim_wheel(path: Path, patterns: tuple[str, ...], check: bool = False) -> tuple[int, int]:
    """Rewrite the wheel at `path` without its members `dropped` by `patterns` (RECORD updated).
    Returns (members dropped, compressed bytes saved); (0, 0) when nothing matches."""
    with zipfile.ZipFile(path) as z:
        infos = z.infolist()
        gone = set(dropped([i.filename for i in infos], patterns))
        if not gone or check:
            return len(gone), sum(i.compress_size for i in infos if i.filename in gone)
        tmp = path.with_suffix(".slim")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info in infos:
                if info.filename in gone:
                    continue
                data = z.read(info)
                if info.filename.endswith(".dist-info/RECORD"):
                    data = slim_record(data.decode(), gone).encode()
                out.writestr(info, data, compress_type=zipfile.ZIP_DEFLATED)
    saved = path.stat().st_size - tmp.stat().st_size
    tmp.replace(path)
    return len(gone), saved


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--dir", type=Path, default=WHEEL_DIR)
    p.add_argument("--check", action="store_true", help="report what would be dropped, change nothing")
    args = p.parse_args(argv)
    wheels = sorted(args.dir.glob("*.whl"))
    if not wheels:
        print(f"error: no wheels in {args.dir} (run ../shared/tools/gpu-wheels first)", file=sys.stderr)
        return 2
    for wheel in wheels:
        for prefix, members in DROP.items():
            if wheel.name.startswith(prefix):
                n, saved = slim_wheel(wheel, members, check=args.check)
                verb = "would drop" if args.check else "dropped"
                print(f"{wheel.name}: {verb} {n} files ({saved / 2**20:.1f} MiB)" if n else
                      f"{wheel.name}: already slim")
    return 0


if __name__ == "__main__":
    sys.exit(main())
