"""``python -m macpherson``: the command line (:func:`macpherson.cli.main`)."""

import sys

try:
    from .cli import main
except KeyboardInterrupt:  # Ctrl-C while the libraries load
    print("macpherson: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
