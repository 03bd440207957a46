"""The exported C library (issue 24): self-contained C99 that builds with every warning an
error, reproduces the Python controller on its host test's vectors, is written whole or not
at all, and refuses a measurement that is not a number."""

import json
import math
import re
import shutil
import subprocess

import numpy as np
import pytest

from gyrodesign.export import CompiledController, build_library, write_controller_library
from gyrodesign.errors import ParameterError
from gyrodesign.export import c_library
from gyrodesign.export.compiled import compiler, host_test
from gyrodesign.stabilisers.active import active_vehicle, named_schedule
from gyrodesign.stabilisers.discrete import discrete_controller

needs_compiler = pytest.mark.skipif(compiler() is None, reason="no C compiler (cc, gcc or "
                                    "clang) on this machine: .ci/run installs gcc where it can")


@pytest.fixture(scope="module")
def bike(reference):
    return active_vehicle(reference)


@pytest.fixture(scope="module")
def controllers(bike):
    return {"table2": discrete_controller(bike, named_schedule(bike, "table2"), 400.0,
                                          torque_limit=150.0),
            "braking-observer": discrete_controller(bike, named_schedule(bike, "braking"),
                                                    500.0, observer=True)}


@needs_compiler
@pytest.mark.parametrize("kind", ["table2", "braking-observer"])
def test_library_builds_strictly_and_reproduces_the_python_controller(controllers, kind,
                                                                       tmp_path):
    files = write_controller_library(controllers[kind], tmp_path)
    assert sorted(f.name for f in files) == sorted(c_library.LIBRARY_FILES)
    tested = host_test(tmp_path, bench_calls=1000)
    assert tested["passed"], tested["vectors"]
    assert tested["vectors"].startswith(f"{c_library.VECTOR_COUNT} vectors, 0 differ")
    assert tested["object_bytes"] > 1000 and tested["ns_per_call"] > 0
    assert not (tmp_path / "gd_controller.o").exists()       # built in a copy


def test_library_is_self_contained(controllers, tmp_path):
    """No header but math.h (and its own), no allocation, every measurement with its unit."""
    write_controller_library(controllers["braking-observer"], tmp_path)
    code = (tmp_path / "gd_controller.c").read_text() + (tmp_path / "gd_law.inc").read_text()
    assert set(re.findall(r"#include\s+(\S+)", code)) == {"<math.h>", '"gd_controller.h"',
                                                         '"gd_law.inc"'}
    assert not re.search(r"\b(malloc|calloc|realloc|free)\s*\(", code)
    header = (tmp_path / "gd_controller.h").read_text()
    for name in controllers["braking-observer"].measurements:
        assert re.search(rf"double {name};\s+/\* .*, {c_library.UNITS[name]} \*/", header)
    meta = json.loads((tmp_path / "controller.json").read_text())
    assert meta["observer"] and meta["rate_hz"] == 500.0


@needs_compiler
@pytest.mark.skipif(shutil.which("make") is None, reason="no make on this machine")
def test_makefile_builds_and_runs_the_host_test(controllers, tmp_path):
    write_controller_library(controllers["table2"], tmp_path)
    done = subprocess.run(["make", "test"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "0 differ by more than 1e-9" in done.stdout


@needs_compiler
def test_the_header_compiles_on_its_own(controllers, tmp_path):
    """A program using the header's macros needs nothing else (INFINITY: math.h)."""
    write_controller_library(controllers["braking-observer"], tmp_path)
    (tmp_path / "use.c").write_text('#include "gd_controller.h"\n'
                                    "double limit(void) { return GD_SWING_TORQUE_LIMIT; }\n")
    done = subprocess.run([compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", "-c",
                           "use.c"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr


@needs_compiler
def test_an_overflow_is_refused_not_turned_into_full_torque(controllers, tmp_path):
    """Measurements of 1e308 overflow the law to NaN, which fmax would pass as -T_max:
    gd_step returns GD_NOT_FINITE (3), torque 0, and keeps the state."""
    write_controller_library(controllers["table2"], tmp_path)
    build_library(tmp_path)
    compiled = CompiledController(tmp_path)
    huge = np.array([1e308, -1e308] * 5)
    with pytest.raises(RuntimeError, match="gd_step returned 3"):
        compiled.step(20.0, 0.0, huge, np.zeros(10))


@needs_compiler
def test_not_a_number_is_refused_and_keeps_the_state(controllers, tmp_path):
    write_controller_library(controllers["braking-observer"], tmp_path)
    build_library(tmp_path)
    compiled = CompiledController(tmp_path)
    y, estimate = np.full(5, 0.01), np.full(10, 0.02)
    torque, _, _ = compiled.step(20.0, -1.0, y, estimate)
    assert torque == pytest.approx(controllers["braking-observer"].step(20.0, -1.0, y,
                                                                        estimate)[0], abs=1e-12)
    for bad in (math.nan, math.inf):
        with pytest.raises(RuntimeError, match="gd_step returned 1"):
            compiled.step(bad, 0.0, y, estimate)
        with pytest.raises(RuntimeError, match="gd_step returned 1"):
            compiled.step(20.0, 0.0, np.array([0.0, bad, 0.0, 0.0, 0.0]), estimate)


def test_a_failed_export_leaves_the_folder_as_it_was(controllers, tmp_path, monkeypatch):
    (tmp_path / "gd_controller.h").write_text("the old header\n")
    (tmp_path / "mine.txt").write_text("a file of the user's\n")

    def broken(controller, count=0):
        raise OSError("disk full")
    monkeypatch.setattr(c_library, "_test_vectors", broken)
    with pytest.raises(OSError, match="disk full"):
        write_controller_library(controllers["table2"], tmp_path)
    monkeypatch.undo()

    def failing_test(folder):
        raise RuntimeError("the host test failed")
    with pytest.raises(RuntimeError, match="host test failed"):
        write_controller_library(controllers["table2"], tmp_path, verify=failing_test)
    (tmp_path / "README.md").mkdir()                 # a folder where a file must go
    (tmp_path / "README.md" / "x").write_text("")
    with pytest.raises(ParameterError, match="'README.md' is a folder there"):
        write_controller_library(controllers["table2"], tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["README.md", "gd_controller.h",
                                                         "mine.txt"]
    assert (tmp_path / "gd_controller.h").read_text() == "the old header\n"


def test_operation_count_covers_the_observer_arithmetic(controllers):
    """At least the observer's products (M (y - C x_bar): 2*10*5, Phi x_hat: 2*100, K x_hat:
    2*10) and the bilinear blends of its tables (4 corners x 2 flops x 160 entries)."""
    full = c_library.operation_count(controllers["table2"])
    observed = c_library.operation_count(controllers["braking-observer"])
    assert full["flops"] >= 2 * 10 + 2 * 2 * 10            # K x and K's linear blend
    assert observed["flops"] >= 100 + 200 + 20 + 4 * 2 * 160
    assert observed["comparisons"] >= len(controllers["braking-observer"].observer_speeds)
