"""Structure Omega(n, k, q) of equation (2): every rule, and the derived properties."""

from __future__ import annotations

import dataclasses
import fractions

import numpy as np
import pytest

from qconvex import InvalidStructureError, Structure


@pytest.mark.parametrize(
    ("n", "k", "q"),
    [(1, 1, 0), (2, 1, 1), (2, 2, 0), (3, 2, 1), (4, 1, 3), (6, 3, 3), (6, 6, 0), (7, 2, 0)],
)
def test_valid_structures_and_derived_properties(n: int, k: int, q: int) -> None:
    structure = Structure(n, k, q)
    assert (structure.order, structure.relative_degree, structure.internal_model_order) == (n, k, q)
    assert structure.numerator_degree == n - k
    assert structure.free_coefficients == n - k - q
    assert structure.is_classical is (n == k + q)
    assert str(structure) == f"Omega(n={n}, k={k}, q={q})"


def test_keyword_construction_and_equality() -> None:
    structure = Structure(order=3, relative_degree=2, internal_model_order=1)
    assert structure == Structure(3, 2, 1)
    assert structure != Structure(3, 2, 0)
    assert hash(structure) == hash(Structure(3, 2, 1))


def test_structure_is_frozen() -> None:
    structure = Structure(3, 2, 1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        structure.order = 4  # type: ignore[misc]


def test_numpy_integers_are_accepted_and_stored_as_int() -> None:
    structure = Structure(np.int64(4), np.int32(2), np.uint8(1))
    assert structure == Structure(4, 2, 1)
    for value in (structure.order, structure.relative_degree, structure.internal_model_order):
        assert type(value) is int


@pytest.mark.parametrize(
    ("n", "k", "q", "rule"),
    [
        (0, 1, 0, r"order n=0 violates n >= 1"),
        (-2, 1, 0, r"order n=-2 violates n >= 1"),
        (3, 0, 0, r"relative_degree k=0 violates k >= 1"),
        (3, -1, 0, r"relative_degree k=-1 violates k >= 1"),
        (2, 3, 0, r"relative_degree k=3 violates k <= n \(order n=2\)"),
        (3, 1, -1, r"internal_model_order q=-1 violates q >= 0"),
        (3, 2, 2, r"internal_model_order q=2 violates q <= n - k = 1"),
        (4, 4, 1, r"internal_model_order q=1 violates q <= n - k = 0"),
    ],
)
def test_each_rule_of_equation_2_is_named(n: int, k: int, q: int, rule: str) -> None:
    with pytest.raises(InvalidStructureError, match=rule):
        Structure(n, k, q)


def test_q_above_n_minus_k_suggests_the_needed_order() -> None:
    with pytest.raises(InvalidStructureError, match=r"raise the order to at least 5"):
        Structure(4, 3, 2)


def test_k_above_n_suggests_the_needed_order() -> None:
    with pytest.raises(InvalidStructureError, match=r"raise the order to at least 4"):
        Structure(2, 4, 0)


@pytest.mark.parametrize(
    ("arguments", "name", "type_name"),
    [
        ((3.0, 1, 0), "order", "float"),
        ((3, 1.5, 0), "relative_degree", "float"),
        ((3, 1, 0.0), "internal_model_order", "float"),
        ((True, 1, 0), "order", "bool"),
        ((3, True, 0), "relative_degree", "bool"),
        ((3, 1, False), "internal_model_order", "bool"),
        (("3", 1, 0), "order", "str"),
        ((3, None, 0), "relative_degree", "NoneType"),
        ((3, 1, fractions.Fraction(1)), "internal_model_order", "Fraction"),
        ((np.float64(3), 1, 0), "order", "float64"),
        ((np.bool_(True), 1, 0), "order", "bool"),
    ],
)
def test_non_integers_and_bools_are_rejected(arguments, name: str, type_name: str) -> None:
    with pytest.raises(InvalidStructureError, match=rf"{name} must be an integer, got .* of type {type_name}"):
        Structure(*arguments)


def test_errors_are_value_errors() -> None:
    with pytest.raises(ValueError):
        Structure(1, 2, 0)
