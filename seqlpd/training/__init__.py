"""Training the learned descriptors (imports torch: load only when training)."""
