"""The command lines: one ``pendubot`` command with subcommands, and the shared argument helpers."""
