"""lipidflow.diagnostics."""
