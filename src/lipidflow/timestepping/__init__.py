"""lipidflow.timestepping."""
