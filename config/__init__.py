"""The experiment's configuration: typed tables whose defaults are the paper's numbers."""
