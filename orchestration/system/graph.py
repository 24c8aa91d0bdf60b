"""Dependency graphs of a system: algebraic loops, the initialization order of
variables and the order of components (the propagation schedule of each
algorithm is made in execution/schedule.py).

Variable graph: a node is (component, variable); a connection is an edge
output -> input, and inside an FMU each input an output depends on directly
(ModelStructure) is an edge input -> output."""

from ..errors import CosimError


def variable_graph(components, connections, deps_of):
    """deps_of(component) -> {output: inputs it depends on directly}."""
    edges = {}
    for c in connections:
        edges.setdefault((c.src_comp, c.src_var), []).append(((c.dst_comp, c.dst_var), c))
    for name, comp in components.items():
        for out, inputs in deps_of(comp).items():
            for inp in sorted(inputs):
                edges.setdefault((name, inp), []).append(((name, out), None))
    return edges


def find_cycle(edges):
    """A list of (node, edge-label) forming a cycle, or None."""
    state, stack = {}, []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt, label in edges.get(node, []):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in list(edges):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def check_algebraic_loops(components, connections, deps_of, phase):
    edges = variable_graph(components, connections, deps_of)
    cycle = find_cycle(edges)
    if cycle is None:
        return edges
    chain = " -> ".join(f"{c}.{v}" for c, v in cycle)
    first = next(lab for a, b in zip(cycle, cycle[1:]) for n, lab in edges[a] if n == b and lab is not None)
    raise CosimError(str(first.loc), f"algebraic loop{phase}: {chain} (each input -> output step is a direct "
                     "feedthrough in the FMU's ModelStructure)",
                     "break the loop with a component whose output does not depend directly on its input, "
                     "e.g. a filter or a delay, or remove one of these connections")


def topological_nodes(edges):
    """Variables in an order where every edge goes forward (graph is acyclic)."""
    indeg = {}
    for a, outs in edges.items():
        indeg.setdefault(a, 0)
        for b, _ in outs:
            indeg[b] = indeg.get(b, 0) + 1
    ready = [n for n, d in indeg.items() if d == 0]
    order = []
    while ready:
        n = ready.pop(0)
        order.append(n)
        for b, _ in edges.get(n, []):
            indeg[b] -= 1
            if indeg[b] == 0:
                ready.append(b)
    return order


def step_order(names, connections, is_strong):
    """Gauss-Seidel order of components.

    A connection a -> b is 'strong' (is_strong(c)) when b's input feeds
    through directly to an output of b that goes on to another component: b
    must then come after a, or the value it passes on at the end of the step
    would not match its input. Other connections are 'weak': they are
    followed when possible (newest values first) and broken where they form a
    feedback loop."""
    incoming = {n: {} for n in names}  # b -> {a: strong?}
    for c in connections:
        if c.src_comp == c.dst_comp:
            continue
        incoming[c.dst_comp][c.src_comp] = incoming[c.dst_comp].get(c.src_comp, False) or is_strong(c)
    order, left = [], list(names)
    while left:
        pick = next((n for n in left if not any(a in left for a in incoming[n])), None)
        if pick is None:  # a feedback loop: break weak edges only
            pick = next((n for n in left if not any(s for a, s in incoming[n].items() if a in left)), None)
        if pick is None:  # strong both ways, yet no algebraic loop of variables: config order
            pick = left[0]
        order.append(pick)
        left.remove(pick)
    return order
