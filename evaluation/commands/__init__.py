"""One module per ``robotenis`` subcommand, each with ``add_parser(subparsers)``.

``add_parser`` registers the subcommand and sets ``func`` (taking the parsed
arguments, returning an exit code) as its default.
"""
