"""lipidflow.discretization."""
