"""The command line: one module per command (argparse only), listed in `COMMANDS`."""
