"""numba's on-disk cache of the compiled pipeline: a second process loads what the first
compiled, every variant keeps its own code, and a read-only cache directory only means
compiling again. (Start-up *times* are measured in `recopt bench --startup`, not here.)"""

from __future__ import annotations

import json
import os
import stat
import subprocess
import sys

import pytest

import recopt

_SCRIPT = """
import json, sys
import numpy as np
import recopt
from recopt.allocation._jit import cache_dir
m = recopt.RECModel.load(sys.argv[1])
out = {"cache_dir": cache_dir()}
for method in ("exact", "inverse_clip", "delta_pressure"):
    a = recopt.Allocator(m, method=method)
    b = a.allocate_batch(np.linspace(0.05, 0.7, 7), np.linspace(-30, 30, 7), 20.0)
    out[method] = [b.p1.tolist(), b.p2.tolist(), b.status.tolist()]
if len(sys.argv) > 2:  # a spline model: the nonlinear kernel
    s = recopt.model.load(sys.argv[2])
    b = recopt.Allocator(s).allocate_batch(np.linspace(-0.4, 0.4, 7), np.linspace(-9, 9, 7), 20.0)
    out["nonlinear"] = [b.p1.tolist(), b.p2.tolist(), b.status.tolist()]
print(json.dumps(out))
"""


def _run(path, env, spline=None) -> dict:
    extra = [] if spline is None else [str(spline)]
    r = subprocess.run([sys.executable, "-c", _SCRIPT, str(path), *extra], capture_output=True,
                       text=True, env=env, timeout=600, check=False)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_a_second_process_loads_the_cache_and_each_variant_its_own_code(tmp_path, model):
    from recopt.plant import VirtualRig, pam_rig_protocol, virtual_muscle_pair

    path = model.save(tmp_path / "m.json")
    spline = recopt.fit(VirtualRig(virtual_muscle_pair(), pam_rig_protocol(), seed=0)
                        .measure().torque_map, pressure_model="spline")
    spath = spline.save(tmp_path / "s.json")
    env = {**os.environ, "RECOPT_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("RECOPT_NUMBA_CACHE", None)
    first = _run(path, env, spath)
    assert first["cache_dir"] == str(tmp_path / "cache" / "numba")
    cached = list((tmp_path / "cache" / "numba").rglob("*.nbi"))
    assert any("allocate_one" in p.name for p in cached)
    second = _run(path, env, spath)  # from the cache
    assert second == first and len(first["nonlinear"][0]) == 7
    # the methods differ (the cache did not hand one method's kernel to another)
    assert first["exact"] != first["inverse_clip"] != first["delta_pressure"]
    # and each is what this process computes
    import numpy as np

    from recopt import Allocator

    for method in ("exact", "inverse_clip", "delta_pressure"):
        b = Allocator(model, method=method).allocate_batch(np.linspace(0.05, 0.7, 7),
                                                           np.linspace(-30, 30, 7), 20.0)
        assert first[method] == [b.p1.tolist(), b.p2.tolist(), b.status.tolist()]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_cache_directory_means_compiling_again(tmp_path, model):
    path = model.save(tmp_path / "m.json")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(stat.S_IRUSR | stat.S_IXUSR)
    try:
        env = {**os.environ, "RECOPT_CACHE_DIR": str(locked)}
        out = _run(path, env)
        assert out["cache_dir"] is None and out["exact"][2]
    finally:
        locked.chmod(stat.S_IRWXU)


def test_an_unwritable_cache_path_means_compiling_again(tmp_path, model):
    """(Also as root: a cache 'directory' below a regular file cannot be created.)"""
    path = model.save(tmp_path / "m.json")
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    env = {**os.environ, "RECOPT_CACHE_DIR": str(blocker / "cache")}
    out = _run(path, env)
    assert out["cache_dir"] is None and len(out["exact"][0]) == 7
    off = _run(path, {**os.environ, "RECOPT_NUMBA_CACHE": "0"})
    assert off["cache_dir"] is None and off["exact"] == out["exact"]
