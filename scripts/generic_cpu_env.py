"""Print the shell ``export`` lines that make numpy and numba run as on a generic x86-64-v3 CPU.

    eval "$(python scripts/generic_cpu_env.py [CACHE_DIR])"

The variables and why each is needed: :func:`memforecast.runtime.provenance.generic_x86_64_v3_environment`
(docs/reproducibility.md §4). ``CACHE_DIR`` is numba's cache for the emulated target (default
``$TMPDIR/memforecast-numba-x86-64-v3``). Where nothing can be emulated (not x86-64, or a CPU
without AVX2/FMA) it prints the reason on stderr and exits with status 3.
"""

import os
import shlex
import sys
import tempfile

from memforecast.runtime.provenance import generic_x86_64_v3_environment

DEFAULT_CACHE = os.path.join(tempfile.gettempdir(), "memforecast-numba-x86-64-v3")


def main(argv):
    env, reason = generic_x86_64_v3_environment(argv[0] if argv else DEFAULT_CACHE)
    if env is None:
        print(reason, file=sys.stderr)
        return 3
    print(f"# {reason}")
    for key, value in env.items():
        print(f"export {key}={shlex.quote(value)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
