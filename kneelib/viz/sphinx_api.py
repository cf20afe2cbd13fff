"""Sphinx extension for the API reference (``book/api/``): cross-references to the names a reader writes.

kneelib's docstrings refer to objects the way Python code reaches them: by the name a package re-exports
(``:class:`kneelib.viz.Scene``` for :class:`kneelib.viz.scene.Scene`), by a name the module imported
(``:func:`reconstruct_arm``` in :mod:`kneelib.studies.arm_streams`), or by the name of a sibling module's member. autodoc
documents every object once, under the module that defines it, so Sphinx's own lookup misses those names and the
strict build (``-n``) fails. On ``missing-reference`` this extension imports the name as Python would see it from
the docstring's module, finds where the object is documented, and links there.

A name that imports but is documented nowhere (a private helper, an undocumented constant, an object of numpy or
SymPy: the offline build has no intersphinx inventories) is shown as code without a link. A name that does not
import at all is left to Sphinx, whose warning then fails the build: a typo in a docstring is still caught.

Loaded from ``book/_config.yml`` (``sphinx: local_extensions``).
"""

from __future__ import annotations

import importlib
import types

from sphinx.util.nodes import make_refnode


def lookup(name):
    """The object a dotted ``name`` denotes (importing its module), or None if nothing by that name exists.

    >>> lookup("kneelib.viz.Scene").__name__, lookup("kneelib.spatial.skew").__module__
    ('Scene', 'kneelib.spatial')
    >>> lookup("kneelib.spatial.no_such_function") is None, lookup("") is None
    (True, True)
    """
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except Exception:  # noqa: BLE001 -- not a module (or one that cannot be imported): try a shorter prefix
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def candidates(target, module=None, cls=None):
    """The dotted names ``target`` may mean in a docstring of ``module`` (inside class ``cls``), nearest first:
    a member of the class, of the module, of each enclosing package, then the name as written.

    >>> candidates("Scene", "kneelib.viz.arm_scene")
    ['kneelib.viz.arm_scene.Scene', 'kneelib.viz.Scene', 'kneelib.Scene', 'Scene']
    """
    names = [f"{module}.{cls}.{target}"] if module and cls else []
    if module:
        parts = module.split(".")
        names += [".".join(parts[:i] + [target]) for i in range(len(parts), 0, -1)]
    return list(dict.fromkeys(names + [target]))


def defined_name(obj, name):
    """Where ``obj`` (reached as ``name``) is defined: ``module.qualname`` for classes and functions, else ``name``.

    >>> from kneelib.viz import Scene
    >>> defined_name(Scene, "kneelib.viz.Scene"), defined_name(3.0, "kneelib.x.G")
    ('kneelib.viz.scene.Scene', 'kneelib.x.G')
    """
    if isinstance(obj, (type, types.FunctionType)) and getattr(obj, "__module__", None):
        return f"{obj.__module__}.{obj.__qualname__}"
    return name


def documented_name(target, module, cls, documented):
    """The documented name (a key of ``documented``) that ``target`` in a docstring of ``module`` refers to.

    Returns ``(name, found)``: ``found`` False and ``name`` None when nothing by that name imports; ``name`` None
    with ``found`` True when the object exists but is documented nowhere. A name that imports from nowhere near
    the docstring may still be the one documented kneelib object whose dotted name ends with it (a member of a
    sibling module). ``documented``: the names of the documented objects (the Python domain's object table).

    >>> documented_name("Scene", "kneelib.viz.arm_scene", None, {"kneelib.viz.scene.Scene"})
    ('kneelib.viz.scene.Scene', True)
    >>> documented_name("np", "kneelib.spatial", None, {"kneelib.viz.scene.Scene"})   # numpy: exists, no page
    (None, True)
    >>> documented_name("TreMap", "kneelib.viz.tcp_plots", None, {"kneelib.knee.registration.TreMap"})
    ('kneelib.knee.registration.TreMap', True)
    >>> documented_name("no_such_name", "kneelib.spatial", None, set())
    (None, False)
    """
    for name in candidates(target, module, cls):
        obj = lookup(name)
        if obj is None:
            continue
        where = defined_name(obj, name)
        if where in documented:
            return where, True
        last = name.rsplit(".", 1)[-1]
        same = [k for k in documented if k.rsplit(".", 1)[-1] == last and k.startswith("kneelib.") and lookup(k) is obj]
        return (same[0] if len(same) == 1 else None), True
    ends = [k for k in documented if k.startswith("kneelib.") and k.endswith("." + target)]
    return (ends[0], True) if len(ends) == 1 else (None, False)


def _missing_reference(app, env, node, contnode):
    if node.get("refdomain") != "py":
        return None
    objects = env.get_domain("py").objects
    name, found = documented_name(node["reftarget"], node.get("py:module"), node.get("py:class"), objects)
    if name is not None:
        entry = objects[name]
        return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, name)
    return contnode if found else None


def setup(app):
    """Register the resolver with Sphinx (called by Sphinx when the book's configuration loads this extension).

    >>> class App:
    ...     def connect(self, event, handler):
    ...         print(event, handler.__name__)
    >>> setup(App())
    missing-reference _missing_reference
    {'parallel_read_safe': True, 'parallel_write_safe': True}
    """
    app.connect("missing-reference", _missing_reference)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
