"""fold-harness: evaluation harness for language-conditioned cloth folding."""

__version__ = "0.1.0"
