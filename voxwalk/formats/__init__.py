"""File formats between stages (the stage contract, documented in datasets/README.md)."""
