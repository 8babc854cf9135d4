"""The node hierarchy, scenes and skins (glTF 2.0 "Nodes and Hierarchy", "Scenes", "Skins",
"Instantiation"): a node has at most one parent and the children never form a cycle; scenes
list root nodes; a node's skin, morph weights and mesh agree; a skin's joints share a common
root, in every scene that shows the skin, its skeleton is that root or above it, and its
inverse bind matrices are one MAT4 of floats per joint."""

from __future__ import annotations

from .document import State, accessor_format, format_text, integer
from .issues import ptr
from .layout import use_view


def _children(node: dict, count: int) -> list[int]:
    kids = node.get("children")
    out = [integer(c) for c in kids] if isinstance(kids, list) else []
    return [c for c in out if c is not None and 0 <= c < count]


def _cycles(graph: list[list[int]]) -> set[int]:
    """Nodes that are their own descendants: members of a strongly connected component of the
    children graph with more than one node, or with an edge to themselves (Tarjan's algorithm,
    iterative so a deep hierarchy does not exhaust Python's stack)."""
    index: dict[int, int] = {}
    low: dict[int, int] = {}
    on_stack: set[int] = set()
    stack: list[int] = []
    out: set[int] = set()
    counter = 0
    for root in range(len(graph)):
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            v, k = work.pop()
            if k == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            if k < len(graph[v]):
                work.append((v, k + 1))
                w = graph[v][k]
                if w not in index:
                    work.append((w, 0))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
            if low[v] == index[v]:
                component = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.append(w)
                    if w == v:
                        break
                if len(component) > 1 or v in graph[v]:
                    out.update(component)
    return out


def _root(st: State, node: int) -> int | None:
    """The top of ``node``'s tree (None inside a cycle)."""
    seen = set()
    while node in st.parents:
        if node in seen:
            return None
        seen.add(node)
        node = st.parents[node]
    return node


def _ancestry(st: State, node: int) -> list[int]:
    """``node``, its parent, ... up to its root."""
    out = [node]
    while out[-1] in st.parents and len(out) <= len(st.parents):
        out.append(st.parents[out[-1]])
    return out


def morph_targets(mesh: dict | None) -> int | None:
    prims = mesh.get("primitives") if mesh else None
    if not isinstance(prims, list) or not prims or not isinstance(prims[0], dict):
        return None
    targets = prims[0].get("targets", [])
    return len(targets) if isinstance(targets, list) else None


def skinned(mesh: dict) -> bool:
    prims = mesh.get("primitives")
    return any(isinstance(pr, dict) and isinstance(pr.get("attributes"), dict) and
               "JOINTS_0" in pr["attributes"] and "WEIGHTS_0" in pr["attributes"]
               for pr in (prims if isinstance(prims, list) else []))


def nodes(st: State) -> None:
    items = st.items("nodes")
    graph = [(_children(n, len(items)) if isinstance(n, dict) else []) for n in items]
    for i, kids in enumerate(graph):
        for k, c in enumerate(items[i]["children"] if kids else []):
            c = integer(c)
            if c is None or not 0 <= c < len(items):
                continue
            if c in st.parents:
                st.out.error("second-parent", ptr("", "nodes", i, "children", k), f"node {c} "
                             f"is already a child of node {st.parents[c]}; a node has at most "
                             "one parent")
            else:
                st.parents[c] = i
    for s, scene in st.objects("scenes"):
        roots = scene.get("nodes")
        for k, n in enumerate(roots if isinstance(roots, list) else []):
            n = integer(n)
            if n is not None and n in st.parents:
                st.out.error("scene-node-not-root", ptr("", "scenes", s, "nodes", k), f"node "
                             f"{n} is a child of node {st.parents[n]}; a scene lists root "
                             "nodes only")
    st.in_cycle = _cycles(graph)
    for i in sorted(st.in_cycle):
        st.out.error("node-cycle", ptr("", "nodes", i), f"node {i} is its own descendant: "
                     "its children form a cycle")
    for i, node in st.objects("nodes"):
        p = ptr("", "nodes", i)
        mesh = st.obj("meshes", node.get("mesh"))
        if mesh is None:
            continue
        if st.obj("skins", node.get("skin")) is not None and not skinned(mesh):
            st.out.error("skin-without-joints", p, f"has skin {node['skin']}, but mesh "
                         f"{node['mesh']} has no JOINTS_0 and WEIGHTS_0 attributes to skin")
        elif "skin" not in node and skinned(mesh):
            st.out.note("joints-without-skin", p, f"mesh {node['mesh']} has joints and "
                        "weights, but the node has no skin")
        targets = morph_targets(mesh)
        weights = node.get("weights")
        if isinstance(weights, list) and weights and targets is not None and \
                len(weights) != targets:
            st.out.error("node-weights-count", ptr(p, "weights"), f"{len(weights)} weight(s) "
                         f"for the {targets} morph target(s) of mesh {node['mesh']}")
        if "skin" in node and any(k in node for k in ("matrix", "translation", "rotation",
                                                       "scale")):
            st.out.note("skinned-node-transform", p, "the transform of a node with a "
                        "skinned mesh is ignored (only the joints place the mesh)")


def skins(st: State) -> None:
    for s, skin in st.objects("skins"):
        p = ptr("", "skins", s)
        joints = skin.get("joints")
        valid = [j for j in (integer(v) for v in (joints if isinstance(joints, list) else []))
                 if j is not None and st.obj("nodes", j) is not None]
        if valid and not any(j in st.in_cycle for j in valid):
            roots = {_root(st, j) for j in valid}
            if len(roots) > 1:
                st.out.error("joints-without-common-root", ptr(p, "joints"), "the joints are in "
                             f"{len(roots)} separate node trees; a skin's joints have a common "
                             "root")
            else:
                common = set(_ancestry(st, valid[0]))
                for j in valid[1:]:
                    common &= set(_ancestry(st, j))
                lowest = next(a for a in _ancestry(st, valid[0]) if a in common)
                skeleton = integer(skin.get("skeleton"))
                if skeleton is not None and st.obj("nodes", skeleton) is not None and \
                        skeleton not in _ancestry(st, lowest):
                    st.out.error("skeleton-not-root", ptr(p, "skeleton"), f"node {skeleton} is "
                                 f"neither the joints' common root (node {lowest}) nor above it")
        if "inverseBindMatrices" in skin:
            _inverse_binds(st, skin, ptr(p, "inverseBindMatrices"), len(joints)
                           if isinstance(joints, list) else 0)


def _inverse_binds(st: State, skin: dict, q: str, joints: int) -> None:
    acc = st.obj("accessors", skin["inverseBindMatrices"])
    if acc is None:
        return
    fmt = accessor_format(acc)
    if fmt is not None and fmt != ("MAT4", 5126, False):
        st.out.error("inverse-binds-format", q, f"accessor {skin['inverseBindMatrices']} is "
                     f"{format_text(*fmt)}; inverse bind matrices are MAT4 FLOAT")
    count = integer(acc.get("count"))
    if count is not None and count < joints:
        st.out.error("inverse-binds-count", q, f"{count} inverse bind matrices for {joints} "
                     "joints")
    view = st.obj("bufferViews", acc.get("bufferView")) if "bufferView" in acc else None
    if view is not None:
        if "byteStride" in view:
            st.out.error("inverse-binds-stride", q, f"buffer view {acc['bufferView']} has a "
                         "byteStride; inverse bind matrices are tightly packed")
        use_view(st, acc["bufferView"], "inverse bind matrix", q)


def scenes(st: State) -> None:
    """glTF 2.0 "Joint Hierarchy": "When a skin is referenced by a node within a scene, the
    common root MUST belong to the same scene"."""
    items = st.items("nodes")
    for _, scene in st.objects("scenes"):
        roots = scene.get("nodes")
        members: set[int] = set()
        todo = [r for r in (integer(v) for v in (roots if isinstance(roots, list) else []))
                if r is not None and 0 <= r < len(items)]
        while todo:
            n = todo.pop()
            if n in members:
                continue
            members.add(n)
            if isinstance(items[n], dict):
                todo.extend(_children(items[n], len(items)))
        for n in sorted(members):
            node = items[n]
            skin = st.obj("skins", node.get("skin")) if isinstance(node, dict) else None
            if skin is None or not isinstance(skin.get("joints"), list):
                continue
            joints = [j for j in (integer(v) for v in skin["joints"])
                      if j is not None and 0 <= j < len(items) and j not in st.in_cycle]
            tops = {_root(st, j) for j in joints}
            if len(tops) == 1 and not tops <= members:
                st.out.error("skin-outside-scene", ptr("", "nodes", n), f"the node is in a "
                             f"scene, but the joints of skin {node['skin']} are not")
