"""Built-in clusterers: K-means++ with the elbow method and a distance cap, and canopy."""
