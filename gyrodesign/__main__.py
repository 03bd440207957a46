"""``python -m gyrodesign`` runs the command line."""

from .cli import app

app(prog_name="gyrodesign")
