"""Evaluation against the paper: test motions, baseline mappings, metrics, comparisons."""
