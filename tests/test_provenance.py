"""The reproducibility contract (docs/reproducibility.md): what a result records about the CPU and
libraries that made it, and that another instruction set changes SNRs only within the contract."""

import json
import os
import subprocess
import sys
import tempfile
from importlib import metadata
from types import SimpleNamespace

import numpy as np
import pytest

from memforecast.runtime import provenance
from memforecast.runtime.provenance import SNR_RTOL, generic_x86_64_v3_environment, platform_fingerprint

GENERIC_CACHE = os.path.join(tempfile.gettempdir(), "memforecast-numba-x86-64-v3")


def generic_environment():
    env, reason = generic_x86_64_v3_environment(GENERIC_CACHE)
    if env is None:
        pytest.skip(reason)
    return dict({k: v for k, v in os.environ.items() if k not in provenance.CPU_ENVIRONMENT}, **env)


def test_fingerprint_names_this_processs_instruction_set_and_versions():
    import numpy

    print_ = platform_fingerprint()
    assert print_ == platform_fingerprint()            # nothing in it changes between calls
    assert print_["versions"]["numpy"] == numpy.__version__
    for name in ("scipy", "numba", "llvmlite"):
        assert print_["versions"][name] == metadata.version(name)
    enabled = print_["numpy_simd_enabled"]
    assert print_["numpy_simd"] == (enabled[-1] if enabled else print_["numpy_simd_baseline"][-1])
    assert print_["numba_target"]["cpu_features"] == "host" or "NUMBA_CPU_FEATURES" in os.environ
    assert not {"time", "date", "hostname", "node"} & set(print_)


def test_fingerprint_follows_the_cpu_environment_variables():
    """Under the emulated x86-64-v3 target numpy runs no AVX-512 loop, numba compiles without
    AVX-512 and OpenBLAS runs its Haswell kernels, and the fingerprint says so."""
    env = generic_environment()
    code = "import json; from memforecast.runtime.provenance import platform_fingerprint as f; print(json.dumps(f()))"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    generic = json.loads(out.stdout)
    assert not any(n == "X86_V4" or n.startswith("AVX512") for n in generic["numpy_simd_enabled"])
    assert generic["numba_target"] == dict(platform_fingerprint()["numba_target"], cpu_name="x86-64-v3",
                                           cpu_features=provenance.GENERIC_NUMBA_CPU_FEATURES, avx512f=False)
    assert generic["environment"]["NUMBA_CPU_NAME"] == "x86-64-v3"
    if generic["numpy_blas"].get("library") == "openblas":
        assert generic["numpy_blas"]["architecture"] == "Haswell"


LOOKUP = """
import sys
import numpy as np
from memforecast.grid import load_grid
rng = np.random.default_rng(7)
n = 20000
args = (10 ** rng.uniform(4.2, 7.9, n), rng.uniform(1, 8, n), rng.uniform(-0.9, 0.9, n), rng.uniform(-0.9, 0.9, n),
        10 ** rng.uniform(3, 5.5, n), np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 6.28, n),
        rng.uniform(0, 3.14, n), rng.uniform(0, 6.28, n), np.arcsin(rng.uniform(-1, 1, n)), rng.uniform(0, 1.2e8, n))
grid = load_grid()
np.save(sys.argv[1], np.stack(grid.snr(*args) + (grid.snr_osc(*args),)))
"""


def test_snr_lookups_on_a_generic_x86_64_v3_target_agree_within_the_contract(tmp_path):
    """The shipped grid's lookups of 20000 random binaries, natively and on the emulated generic
    target (numpy's and numba's other SIMD paths): SNRs within SNR_RTOL, the same NaNs and the
    same side of every cut."""
    from memforecast.grid.interp import default_grid_path
    from memforecast.population.stats import STATISTICS

    if not os.path.isfile(default_grid_path()):
        pytest.skip("no shipped grid in this checkout")
    env = generic_environment()
    native_env = {k: v for k, v in os.environ.items() if k not in provenance.CPU_ENVIRONMENT}
    results = []
    for name, e in (("native", native_env), ("generic", env)):
        subprocess.run([sys.executable, "-c", LOOKUP, str(tmp_path / name)], env=e, check=True, timeout=600)
        results.append(np.load(tmp_path / f"{name}.npy"))
    native, generic = results
    assert np.array_equal(np.isnan(native), np.isnan(generic)) and np.isfinite(native).mean() > 0.5
    np.testing.assert_allclose(generic, native, rtol=SNR_RTOL)
    for count in STATISTICS.counts:
        a, b = (count.mask(SimpleNamespace(snr_tot=r[0], snr_mem=r[1], snr_osc=r[2])) for r in results)
        assert np.array_equal(a, b), count.key
