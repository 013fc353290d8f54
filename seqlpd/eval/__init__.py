"""Evaluation protocols: loop closure (precision-recall) and place recognition (Recall@N)."""
