"""Built-in matchers (single frame, SeqSLAM) and the coarse-to-fine cluster index."""
