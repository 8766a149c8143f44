"""Command-line interface (typer), with Hydra overrides as arguments."""
