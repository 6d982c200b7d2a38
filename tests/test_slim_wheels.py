"""experiments/gpu/slim_wheels.py: a wheel loses the members it never imports, RECORD follows, the
rest is byte for byte what it was, and a second pass changes nothing."""

from __future__ import annotations

import importlib.util
import zipfile
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "slim_wheels", Path(__file__).resolve().parents[1] / "experiments" / "gpu" / "slim_wheels.py")
SW = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(SW)

MEMBERS = {
    "mujoco/mjx/__init__.py": b"from mujoco.mjx._src.io import *\n",
    "mujoco/mjx/_src/io.py": b"x = 1\n" * 100,
    "mujoco/mjx/test_data/humanoid/humanoid.xml": b"<mujoco/>" * 1000,
    "mujoco/mjx/test_data/barkour_v0/assets/body.stl": bytes(range(256)) * 400,
}


def _wheel(path: Path) -> Path:
    record = "".join(f"{name},sha256=abc,{len(data)}\n" for name, data in MEMBERS.items())
    record += "mujoco_mjx-3.17.0.dist-info/RECORD,,\n"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in MEMBERS.items():
            z.writestr(name, data)
        z.writestr("mujoco_mjx-3.17.0.dist-info/RECORD", record)
    return path


def test_a_wheel_loses_its_test_data_and_its_record_follows(tmp_path):
    wheel = _wheel(tmp_path / "mujoco_mjx-3.17.0-py3-none-any.whl")
    before = wheel.stat().st_size
    assert SW.slim_wheel(wheel, ("mujoco/mjx/test_data/",), check=True)[0] == 2
    assert wheel.stat().st_size == before  # --check changes nothing
    n, saved = SW.slim_wheel(wheel, ("mujoco/mjx/test_data/",))
    assert n == 2 and saved > 0 and wheel.stat().st_size == before - saved
    with zipfile.ZipFile(wheel) as z:
        assert z.testzip() is None
        names = set(z.namelist())
        assert names == {"mujoco/mjx/__init__.py", "mujoco/mjx/_src/io.py", "mujoco_mjx-3.17.0.dist-info/RECORD"}
        for name in ("mujoco/mjx/__init__.py", "mujoco/mjx/_src/io.py"):
            assert z.read(name) == MEMBERS[name]
        record = z.read("mujoco_mjx-3.17.0.dist-info/RECORD").decode()
    assert "test_data" not in record and "mujoco/mjx/_src/io.py,sha256=abc,600" in record
    assert SW.slim_wheel(wheel, ("mujoco/mjx/test_data/",)) == (0, 0)  # already slim


def test_the_cli_slims_the_mjx_wheel_only_and_refuses_an_empty_folder(tmp_path, capsys):
    assert SW.main(["--dir", str(tmp_path)]) == 2
    assert "no wheels" in capsys.readouterr().err
    mjx = _wheel(tmp_path / "mujoco_mjx-3.17.0-py3-none-any.whl")
    other = _wheel(tmp_path / "brax-0.14.2-py3-none-any.whl")  # the same members, another wheel: left alone
    size = other.stat().st_size
    assert SW.main(["--dir", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "mujoco_mjx-3.17.0-py3-none-any.whl: dropped 2 files" in out
    assert other.stat().st_size == size and mjx.stat().st_size < size
    assert SW.main(["--dir", str(tmp_path)]) == 0 and "already slim" in capsys.readouterr().out


@pytest.mark.parametrize("line", ["", "a,b,c"])
def test_slim_record_keeps_what_stays(line):
    assert SW.slim_record(f"{line}\nx/test_data/y,h,1\n", {"x/test_data/y"}).strip() == line


def test_the_core_wheel_keeps_what_mujoco_imports_and_loses_docs_headers_tests_and_the_viewer():
    names = ["mujoco/__init__.py", "mujoco/libmujoco.so.4.0.1", "mujoco/_structs.cpython-312-x86_64-linux-gnu.so",
             "mujoco/_render.cpython-312-x86_64-linux-gnu.so", "mujoco/plugin/libsensor.so", "mujoco/viewer.py",
             "mujoco/rendering/classic/renderer.py", "mujoco/doc/XMLreference.rst", "mujoco/include/mujoco/mujoco.h",
             "mujoco/testdata/msh.xml", "mujoco/sysid/__init__.py", "mujoco/bindings_test.py",
             "mujoco/_simulate.cpython-312-x86_64-linux-gnu.so", "mujoco_core-4.0.1.dist-info/RECORD"]
    gone = set(SW.dropped(names, SW.DROP["mujoco_core-"]))
    assert gone == {"mujoco/doc/XMLreference.rst", "mujoco/include/mujoco/mujoco.h", "mujoco/testdata/msh.xml",
                    "mujoco/sysid/__init__.py", "mujoco/bindings_test.py",
                    "mujoco/_simulate.cpython-312-x86_64-linux-gnu.so"}
