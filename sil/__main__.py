"""python -m sil run|plot|mc ... (see sil/cli.py)."""
import sys

from sil.cli import main

sys.exit(main())
