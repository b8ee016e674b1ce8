"""python -m sil run|plot|mc ... (see sil/cli.py)."""
import os
import sys

from sil.cli import main


def _run() -> int:
    """main(), with a reader that closed our stdout (`... | head`) ending the command quietly, as the
    shell's own tools do, instead of with a traceback: whatever the command wrote to disk is complete by
    then, only the rest of its printout is lost."""
    try:
        try:
            return main()
        finally:                                      # also for argparse's SystemExit (--help, usage)
            sys.stdout.flush()
    except BrokenPipeError:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())         # the interpreter's final flush must not fail again
        return 128 + 13                               # as if killed by SIGPIPE


sys.exit(_run())
