"""``python -m macpherson``: the command line (:func:`macpherson.cli.main.main`)."""

import sys

try:
    from macpherson.cli.main import main
except KeyboardInterrupt:  # Ctrl-C while the libraries load
    print("macpherson: interrupted", file=sys.stderr)
    raise SystemExit(130) from None

raise SystemExit(main())
