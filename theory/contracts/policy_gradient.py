"""The input contract of reference/policy_gradient.py (being written)."""
