"""The batches of FMI calls each algorithm makes at a communication point,
from a Plan: [(kind, component, [variables])], kind "set" (connected inputs
from their sources) or "get" (outputs)."""


def needed_outputs(plan):
    """{component: [Variable]} read each step: connected outputs, and what is
    recorded (a connected input is recorded through its source)."""
    wanted = {n: [] for n in plan.components}
    for c in plan.connections:
        if c.src not in wanted[c.src_comp]:
            wanted[c.src_comp].append(c.src)
    for cname, v in plan.record:
        c = plan.feeding.get((cname, v.name))
        comp, var = (c.src_comp, c.src) if c else (cname, v)
        if var not in wanted[comp]:
            wanted[comp].append(var)
    return wanted


def propagation_graph(plan, wanted):
    """Nodes (kind, component, variable) and edges {node: [nodes after it]}:
    source output -> input, input -> output with direct feedthrough."""
    nodes, edges = set(), {}
    connected_in = {}
    for c in plan.connections:
        src, dst = ("get", c.src_comp, c.src_var), ("set", c.dst_comp, c.dst_var)
        nodes.update((src, dst))
        edges.setdefault(src, []).append(dst)
        connected_in.setdefault(c.dst_comp, set()).add(c.dst_var)
    for cname, variables in wanted.items():
        ins = connected_in.get(cname, set())
        for v in variables:
            node = ("get", cname, v.name)
            nodes.add(node)
            if v.causality == "output":
                deps = plan.components[cname].info.feedthrough.get(v.name, frozenset()) & ins
            elif v.causality == "local":  # dependencies unknown: read after all inputs are set
                deps = ins
            else:
                deps = ()
            for u in deps:
                edges.setdefault(("set", cname, u), []).append(node)
    return nodes, edges


def one_batch_each(plan, wanted):
    """Jacobi: one set batch (every connected input) and one get batch (every
    needed output) per component, in step order: (sets, gets)."""
    sets = [("set", n, [c.dst_var for c in plan.connections if c.dst_comp == n]) for n in plan.order]
    gets = [("get", n, [v.name for v in wanted[n]]) for n in plan.order]
    return [b for b in sets if b[2]], [b for b in gets if b[2]]


def propagation_schedule(nodes, edges, order):
    """Batches of FMI calls that make the values at one communication point
    consistent: [(kind, component, [variables])], kind "set" (inputs from
    their sources) or "get" (outputs), in an order where every value is read
    after what it depends on was written.

    nodes: {(kind, component, variable)}; edges: {node: [nodes after it]}
    (source output -> input, input -> output with direct feedthrough).
    Each batch becomes one call per type, so batches are made as large as the
    dependencies allow: a component's inputs or outputs are split in two only
    when a value must go out of it and come back (the plant's theta goes to
    the controller, whose voltages come back to the plant)."""
    indeg = {n: 0 for n in nodes}
    for a in nodes:
        for b in edges.get(a, ()):
            indeg[b] += 1
    rank = {name: i for i, name in enumerate(order)}
    left = set(nodes)
    batches = []
    while left:
        ready = {}
        for n in left:
            if indeg[n] == 0:
                ready.setdefault((n[0], n[1]), []).append(n)
        pending = {}
        for n in left:
            pending[(n[0], n[1])] = pending.get((n[0], n[1]), 0) + 1

        def unlocks(group):
            taken = set(ready[group])
            hits = {}
            for n in taken:
                for b in edges.get(n, ()):
                    hits[b] = hits.get(b, 0) + 1
            return sum(1 for b, c in hits.items() if b not in taken and indeg[b] == c)

        def must_split(group):
            """True when a not-yet-ready value of the group depends on its ready part."""
            seen, todo = set(), list(ready[group])
            while todo:
                for b in edges.get(todo.pop(), ()):
                    if b not in seen:
                        seen.add(b)
                        todo.append(b)
            return any((n[0], n[1]) == group and indeg[n] > 0 for n in seen)

        def preference(group):
            if len(ready[group]) == pending[group]:  # complete: one call does the whole group
                return (0, 0, rank[group[1]], group[0] != "get")
            return (1 if must_split(group) else 2, -unlocks(group), rank[group[1]], group[0] != "get")

        if not ready:
            raise AssertionError(f"no consistent order for {sorted(left)}")  # algebraic loops are refused before
        group = min(ready, key=preference)
        batch = sorted(ready[group], key=lambda n: n[2])
        for n in batch:
            left.discard(n)
            for b in edges.get(n, ()):
                indeg[b] -= 1
        batches.append((group[0], group[1], [n[2] for n in batch]))
    return batches
