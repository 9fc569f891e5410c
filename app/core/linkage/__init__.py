"""Closed-loop linkage fingers (document 003): four-bars, loop closure, transmission matrix, quasistatics."""
