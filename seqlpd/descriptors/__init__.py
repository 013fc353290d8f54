"""Built-in descriptor extractors."""
