"""Evaluation against ground truth (stereo metrics, map precision/recall)."""
