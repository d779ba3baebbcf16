"""Developer tools of rlref (not installed): mutation testing in :mod:`tools.mutate`."""
