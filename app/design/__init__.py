"""Design optimisation of linkage fingers (document 003's NSGA-II dimensional synthesis, with pymoo)."""
