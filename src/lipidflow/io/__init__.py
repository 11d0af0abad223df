"""lipidflow.io."""
