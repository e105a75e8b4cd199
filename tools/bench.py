#!/usr/bin/env python
"""Thin wrapper: ``python tools/bench.py [--json] [--quick] ...`` is ``neurodob bench ...``."""
import sys

from neurodob.cli import main

if __name__ == "__main__":
    sys.exit(main(["bench", *sys.argv[1:]]))
