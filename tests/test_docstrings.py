"""Docstring checks in the style of python-control's ``docstrings_test.py``.

Every function and class exported by ``qconvex.__all__`` has a docstring; every
argument of an exported function, of an exported class's constructor and of the
public methods of exported classes appears in the docstring's numpydoc
"Parameters" section (dataclass constructors may document their fields under
"Attributes").  A new undocumented argument makes this test fail.

numpydoc itself is not a dependency, so the sections are read by the small parser
below (section title, dashed underline, entries ``name : type`` at the section's
indentation; ``a, b : float`` documents both).
"""

from __future__ import annotations

import dataclasses
import enum
import inspect
import pathlib
import re

import pytest

import qconvex

SECTION = re.compile(r"^(?P<indent>[ \t]*)(?P<title>[A-Z][A-Za-z ]+)\n(?P=indent)-{3,}[ \t]*$", re.MULTILINE)


def sections(docstring: str) -> dict[str, str]:
    """numpydoc sections of a docstring, by title."""
    text = inspect.cleandoc(docstring)
    found = list(SECTION.finditer(text))
    result = {}
    for index, match in enumerate(found):
        end = found[index + 1].start() if index + 1 < len(found) else len(text)
        result[match["title"].strip()] = text[match.end():end]
    return result


def documented_names(docstring: str | None, titles=("Parameters",)) -> set[str]:
    """Names listed in the given sections (``*args``/``**kwargs`` keep their stars)."""
    names: set[str] = set()
    if not docstring:
        return names
    found = sections(docstring)
    for title in titles:
        body = found.get(title, "")
        lines = [line for line in body.splitlines() if line.strip()]
        if not lines:
            continue
        indent = min(len(line) - len(line.lstrip()) for line in lines)
        for line in lines:
            if len(line) - len(line.lstrip()) != indent:
                continue
            head = line.strip().split(" : ")[0].rstrip(":")
            for name in head.split(","):
                names.add(name.strip())
    return names


def signature_names(function) -> list[str]:
    """The documented form of each argument: ``name``, ``*name`` or ``**name``."""
    names = []
    for parameter in inspect.signature(function).parameters.values():
        if parameter.name in ("self", "cls"):
            continue
        prefix = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}.get(parameter.kind, "")
        names.append(prefix + parameter.name)
    return names


def missing(function, docstring, titles=("Parameters",)) -> list[str]:
    documented = documented_names(docstring, titles)
    return [name for name in signature_names(function) if name not in documented and name.lstrip("*") not in documented]


EXPORTED = [(name, getattr(qconvex, name)) for name in qconvex.__all__]
FUNCTIONS = [(name, obj) for name, obj in EXPORTED if inspect.isfunction(obj)]
CLASSES = [(name, obj) for name, obj in EXPORTED if inspect.isclass(obj)]


def own_methods(cls):
    """Public methods and properties defined in qconvex on the class or its qconvex bases."""
    for base in cls.__mro__:
        if not base.__module__.startswith("qconvex"):
            continue
        for name, member in vars(base).items():
            if name.startswith("_"):
                continue
            if inspect.isfunction(member) or isinstance(member, (classmethod, staticmethod, property)):
                yield f"{cls.__name__}.{name}", member


METHODS = sorted({name: member for _, cls in CLASSES for name, member in own_methods(cls)}.items())


def test_everything_in_all_exists() -> None:
    assert len(set(qconvex.__all__)) == len(qconvex.__all__)
    for name in qconvex.__all__:
        assert hasattr(qconvex, name), name
    assert FUNCTIONS and CLASSES


@pytest.mark.parametrize(("name", "obj"), EXPORTED, ids=[name for name, _ in EXPORTED])
def test_exported_object_has_a_docstring(name: str, obj) -> None:
    doc = inspect.getdoc(obj)
    assert doc and doc.strip(), f"qconvex.{name} has no docstring"
    # the one-line summary ends with a period
    assert doc.strip().splitlines()[0].rstrip().endswith("."), f"qconvex.{name}: summary line"


@pytest.mark.parametrize(("name", "function"), FUNCTIONS, ids=[name for name, _ in FUNCTIONS])
def test_every_argument_of_an_exported_function_is_documented(name: str, function) -> None:
    undocumented = missing(function, function.__doc__)
    assert not undocumented, f"qconvex.{name}: arguments missing from 'Parameters': {undocumented}"


@pytest.mark.parametrize(("name", "cls"), CLASSES, ids=[name for name, _ in CLASSES])
def test_constructor_arguments_of_exported_classes_are_documented(name: str, cls) -> None:
    if issubclass(cls, enum.Enum):
        return
    if dataclasses.is_dataclass(cls):
        fields = [item.name for item in dataclasses.fields(cls) if item.init]
        documented = documented_names(cls.__doc__, ("Parameters", "Attributes"))
        undocumented = [item for item in fields if item not in documented]
        assert not undocumented, f"qconvex.{name}: fields missing from 'Parameters'/'Attributes': {undocumented}"
        return
    for base in cls.__mro__:  # the class that defines __init__ documents its arguments
        if "__init__" in vars(base):
            if base.__module__.startswith("qconvex"):
                undocumented = missing(base.__init__, base.__doc__)
                assert not undocumented, f"{base.__name__}.__init__: undocumented {undocumented}"
            break


@pytest.mark.parametrize(("name", "member"), METHODS, ids=[name for name, _ in METHODS])
def test_public_methods_are_documented(name: str, member) -> None:
    function = member.fget if isinstance(member, property) else getattr(member, "__func__", member)
    assert function.__doc__ and function.__doc__.strip(), f"{name} has no docstring"
    if isinstance(member, property):
        return
    undocumented = missing(function, function.__doc__)
    assert not undocumented, f"{name}: arguments missing from 'Parameters': {undocumented}"


# ------------------------------------------------------------ the checker can fail


def _documented(alpha: int, beta: float = 1.0, **options) -> None:
    """Toy.

    Parameters
    ----------
    alpha : int
        A.
    beta : float, optional
        B.
    **options
        C.
    """


def _undocumented(alpha: int, gamma: float = 1.0) -> None:
    """Toy.

    Parameters
    ----------
    alpha : int
        A, with a continuation line that mentions gamma : float in its text.
    """


def _combined(a: float, b: float) -> None:
    """Toy.

    Parameters
    ----------
    a, b : float
        Both.
    """


def test_the_checker_catches_an_undocumented_argument() -> None:
    assert missing(_documented, _documented.__doc__) == []
    assert missing(_undocumented, _undocumented.__doc__) == ["gamma"]
    assert missing(_combined, _combined.__doc__) == []
    assert missing(_combined, "Toy.") == ["a", "b"]


# ------------------------------------------------------------ runnable Examples


#: Every module of the package, subpackages included (their Examples run too).
MODULES = sorted(
    info.name for info in __import__("pkgutil").walk_packages(qconvex.__path__, prefix="qconvex.")
)


def test_every_module_of_the_package_is_walked() -> None:
    files = {
        ".".join(path.relative_to(pathlib.Path(qconvex.__file__).parent.parent).with_suffix("").parts)
        .removesuffix(".__init__")
        for path in pathlib.Path(qconvex.__file__).parent.rglob("*.py")
    }
    assert set(MODULES) == files - {"qconvex"}


@pytest.mark.parametrize("module_name", MODULES)
def test_docstring_examples_run(module_name: str) -> None:
    """The Examples sections of every module are doctests (design()'s once failed before
    the 0 dB crossing fix; those of convex/, hinf/, routes/ and cases/ once never ran)."""
    import doctest
    import importlib

    module = importlib.import_module(module_name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
    assert result.failed == 0, f"{result.failed} of {result.attempted} doctest examples failed in {module_name}"
