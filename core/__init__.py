"""What every part shares: names, the root error, the run-folder format, held Ctrl-C."""
