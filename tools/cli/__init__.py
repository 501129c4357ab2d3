"""The `clipnav` command: parser, commands, options derived from config dataclasses."""
