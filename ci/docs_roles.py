"""A griffe extension for the docs site (mkdocs.yml): the docstrings' Sphinx cross-reference roles
as mkdocstrings links.

The package's docstrings cite each other with Sphinx roles (:class:`~cdrl.agents.training.Algorithm`,
:meth:`step`), which read well in ``help()`` and which mkdocstrings would print as literal text.
This extension rewrites each role, before the docstring is rendered, into the autorefs link
mkdocstrings renders (``[`Algorithm`][cdrl.agents.training.Algorithm]``), resolving a relative
target as Sphinx does: in the enclosing classes, then the enclosing modules, then as written. A
target outside the package (``ValueError``, ``gymnasium.Env``) or private (``_scaled``) has no
page to link to and becomes plain code. A target inside the package that no page documents is
still linked, so that ``mkdocs build --strict`` names it.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?P<role>class|mod|func|meth|attr|data|exc|obj|const):`(?P<body>[^`]+)`")
TITLED = re.compile(r"(?P<title>.+?)\s*<(?P<target>[^>]+)>$")


class SphinxRoles(griffe.Extension):
    """Rewrites every docstring's Sphinx roles into mkdocstrings cross-references."""

    def on_object(self, *, obj: griffe.Object, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        rewrite(obj)

    def on_package(self, *, pkg: griffe.Module, loader: griffe.GriffeLoader, **kwargs: Any) -> None:
        rewrite(pkg)  # the one object on_object never sees


def rewrite(obj: griffe.Object) -> None:
    if obj.docstring is not None and ":" in obj.docstring.value:
        obj.docstring.value = ROLE.sub(lambda match: link(match, obj), obj.docstring.value)


def link(match: re.Match[str], where: griffe.Object) -> str:
    """One role as a link to its target's canonical path, or as code when no page can have it."""
    body = match["body"].strip()
    titled = TITLED.match(body)
    target = (titled["target"] if titled else body).strip().removesuffix("()")
    short = target.startswith("~")
    target = target.lstrip("~.")
    title = titled["title"] if titled else target.rsplit(".", 1)[-1] if short else target
    path = resolve(target, match["role"], where)
    return f"[`{title}`][{path}]" if path else f"`{title}`"


def resolve(target: str, role: str, where: griffe.Object) -> str | None:
    """The canonical path of ``target`` as seen from ``where``; None outside the package or private."""
    scopes: list[griffe.Object] = []
    scope: griffe.Object | None = where
    while scope is not None:
        if scope.is_class or scope.is_module:
            scopes.append(scope)
        scope = scope.parent
    package = scopes[-1].path
    for candidate in [f"{s.path}.{target}" for s in scopes] + [target]:
        found = lookup(candidate, where.modules_collection)
        if found is not None and found.is_module and role != "mod" and found.name in found.members:
            # `from cdrl.rollouts.collect import collect`: at run time the package's attribute is
            # the function, though griffe files the name under the submodule.
            found = lookup(f"{found.path}.{found.name}", where.modules_collection)
        if found is not None:
            return found.path if found.path.split(".")[0] == package and public(found) else None
    return None


def lookup(path: str, modules: griffe.ModulesCollection) -> griffe.Object | None:
    """The object at ``path``, aliases followed to their target at every step (an imported class's
    method); None where nothing is."""
    first, *rest = path.split(".")
    try:
        found = modules[first]
        for name in rest:
            found = (found.final_target if found.is_alias else found).members[name]
        return found.final_target if found.is_alias else found
    except (KeyError, griffe.AliasResolutionError, griffe.CyclicAliasError):
        return None


def public(obj: griffe.Object) -> bool:
    """Whether the docs render ``obj`` (mkdocs.yml filters out members named ``_x``): the object and
    its enclosing classes are public; a private module documented by name (``cdrl._core``) counts."""
    scope: griffe.Object | None = obj
    while scope is not None and not scope.is_module:
        if scope.name.startswith("_") and not scope.name.startswith("__"):
            return False
        scope = scope.parent
    return True
