"""``python -m memforecast`` and the ``memforecast`` program: the command line of :func:`memforecast.cli.main`.

:func:`run` holds SIGINT and SIGTERM (:func:`memforecast.runtime.staging.hold_early_interrupts`) before it
imports the command line, so that an interruption while it starts ends it with one line and status 130.
"""

import sys


def run():
    """Run the ``memforecast`` command line; return its exit status."""
    from .runtime.staging import hold_early_interrupts

    hold_early_interrupts()
    from .cli import main

    return main()


if __name__ == "__main__":
    sys.exit(run())
