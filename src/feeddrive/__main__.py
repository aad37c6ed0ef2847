"""``python -m feeddrive`` runs the command-line interface."""

from feeddrive.cli import main

main()
