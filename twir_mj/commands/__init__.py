"""The subcommands of `twir`, one module each, imported explicitly by `twir_mj.cli`.

Each module has `add_parser(subparsers)`, which adds its parser and sets `func` to the function
that runs it (returning an exit code). Modules import the heavy parts of the library (MuJoCo,
matplotlib) inside those functions, so `twir --help` and bad options stay fast.
"""
