"""The docstring rules of ``test_docstrings.py`` applied to :mod:`qconvex.sampled`.

Every object in ``qconvex.sampled.__all__`` has a docstring and every argument of its
functions, constructors and public methods is documented.  (The Examples of every
module of the package, this subpackage included, run in ``test_docstrings.py``.)
"""

from __future__ import annotations

import dataclasses
import inspect

import pytest

import qconvex.sampled
from test_docstrings import documented_names, missing, own_methods

EXPORTED = [(name, getattr(qconvex.sampled, name)) for name in qconvex.sampled.__all__]
FUNCTIONS = [(name, obj) for name, obj in EXPORTED if inspect.isfunction(obj)]
CLASSES = [(name, obj) for name, obj in EXPORTED if inspect.isclass(obj)]
METHODS = sorted({name: member for _, cls in CLASSES for name, member in own_methods(cls)}.items())


@pytest.mark.parametrize(("name", "obj"), EXPORTED, ids=[name for name, _ in EXPORTED])
def test_exported_object_has_a_docstring(name, obj):
    doc = inspect.getdoc(obj)
    assert doc and doc.strip().splitlines()[0].rstrip().endswith("."), name


@pytest.mark.parametrize(("name", "function"), FUNCTIONS, ids=[name for name, _ in FUNCTIONS])
def test_every_argument_is_documented(name, function):
    assert not missing(function, function.__doc__), name


@pytest.mark.parametrize(("name", "cls"), CLASSES, ids=[name for name, _ in CLASSES])
def test_constructor_arguments_are_documented(name, cls):
    assert dataclasses.is_dataclass(cls), name
    fields = [item.name for item in dataclasses.fields(cls) if item.init]
    documented = documented_names(cls.__doc__, ("Parameters", "Attributes"))
    # fields inherited from a documented qconvex base are documented there
    for base in cls.__mro__[1:]:
        if dataclasses.is_dataclass(base) and base.__module__.startswith("qconvex"):
            documented |= documented_names(base.__doc__, ("Parameters", "Attributes"))
    assert not [f for f in fields if f not in documented], name


@pytest.mark.parametrize(("name", "member"), METHODS, ids=[name for name, _ in METHODS])
def test_public_methods_are_documented(name, member):
    function = member.fget if isinstance(member, property) else getattr(member, "__func__", member)
    assert function.__doc__ and function.__doc__.strip(), name
    if not isinstance(member, property):
        assert not missing(function, function.__doc__), name
