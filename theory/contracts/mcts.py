"""The input contract of reference/mcts.py (being written)."""
