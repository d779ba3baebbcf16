"""Bug: best_action tests the rule's truth instead of its value (`if rule:`), so it always
chooses the child of highest Q, also when the rule says visits."""


def best_action(root, rng, rule="visits"):
    kids = {a: child for a, child in root.children.items() if child.N > 0}
    if rule:
        return max(kids, key=lambda a: kids[a].Q)
    return max(kids, key=lambda a: kids[a].N)
