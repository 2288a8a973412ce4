"""Command-line interface: `cfindi <command> ...`. Each command lives in its own module."""
