"""Tools around a CPF run: recorder, live monitor, bag metrics and figures, single-process loop."""
