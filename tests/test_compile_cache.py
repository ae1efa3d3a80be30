"""The compiled kernels are found by the package's content (hdhils._numba_cache) and shared by
every vehicle whose maps differ only in size or values (hdhils.kernel.record)."""
import os
import shutil
import subprocess
import sys

import numba
import numpy as np

import hdhils
from hdhils import _numba_cache
from hdhils.params import reference
from hdhils.params.io import merge
from hdhils.params.paramset import RawValue
from hdhils.plant.motor import compile_motor_maps

# a compiled function of the package called from Python; prints its cache hits and misses
PROBE = ("import numpy as np, hdhils, hdhils.maps as m; m.interp1(np.array([0.0, 1.0]), np.array([0.0, 2.0]), 0.5, 0);"
         "print(hdhils.__file__, sum(m.interp1.stats.cache_hits.values()), sum(m.interp1.stats.cache_misses.values()))")


def probe(env):
    done = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    path, hits, misses = done.stdout.split()
    return path, int(hits), int(misses)


def test_a_copy_of_the_same_sources_elsewhere_reuses_the_compiled_code(tmp_path):
    """A second environment or a reinstall has the sources at another path with new file times:
    numba's own locator would compile again there."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["HDHILS_CACHE_DIR"] = str(tmp_path / "cache")
    assert probe(env)[1:] == (0, 1)  # compiled
    folder = tmp_path / "cache" / _numba_cache.source_hash()
    assert list(folder.glob("maps.interp1-*.nbi"))  # beside the package's modules' own folders
    copy = tmp_path / "elsewhere"
    shutil.copytree(os.path.dirname(hdhils.__file__), copy / "hdhils")
    path, hits, misses = probe(dict(env, PYTHONPATH=os.pathsep.join([str(copy), env.get("PYTHONPATH", "")])))
    assert path.startswith(str(copy)) and (hits, misses) == (1, 0)  # loaded, not compiled


def test_a_changed_source_gets_a_folder_of_its_own(tmp_path):
    copy = tmp_path / "changed"
    shutil.copytree(os.path.dirname(hdhils.__file__), copy / "hdhils")
    with open(copy / "hdhils" / "maps.py", "a") as f:
        f.write("\n# changed\n")
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
    env.update(HDHILS_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=os.pathsep.join([str(copy), env.get("PYTHONPATH", "")]))
    assert probe(env)[1:] == (0, 1)
    assert [p.name for p in (tmp_path / "cache").iterdir()] != [_numba_cache.source_hash()]


def test_numbas_own_cache_setting_is_respected(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "HDHILS_CACHE_DIR"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    probe(env)
    assert (tmp_path / "mine" / "hdhils" / _numba_cache.source_hash()).is_dir()


def test_maps_that_differ_in_size_and_flatness_give_the_same_kernel_types():
    """Sheet 1's motor maps are flat in voltage (one voltage point kept, a derived array); a
    user's vary (the set's own read-only arrays kept): the records must still type alike."""
    ps = reference("parallel")
    speed = np.asarray(ps["motor_speed"])
    varying = {name: RawValue(np.asarray(ps[name]) * np.linspace(0.95, 1.05, ps[name].shape[2]), "test")
               for name in ("motor_tq_drive", "motor_tq_reduction", "motor_elepower_drive", "motor_elepower_reduction")}
    varying["motor_speed"] = RawValue(np.append(speed[:-1], speed[-1] + 10.0), "test")
    user, _ = merge(ps, varying, "a user's motor")
    flat, kept = compile_motor_maps(ps, 1.0), compile_motor_maps(user, 1.0)
    assert flat.voltage_axis.size == 1 and kept.voltage_axis.size == 3
    assert numba.typeof(flat) == numba.typeof(kept)
