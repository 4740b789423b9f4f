"""Internal helpers: optional imports and scikit-learn compatibility."""
