"""Command line: ``macpherson <command>``; :func:`macpherson.cli.main.main` maps exceptions to
exit codes (2 bad input, 130 interrupted).
"""
