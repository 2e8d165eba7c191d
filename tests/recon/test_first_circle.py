"""A reconstructed branch starts 2.5 cm along its axis from the trunk surface, where it is measured."""

from __future__ import annotations

import numpy as np
import pytest

from prunevis.model.tree import MEASURE_OFFSET_M
from prunevis.recon.first_circle import start_at_offset, trunk_exit
from prunevis.recon.pipeline import trunk_at_height

UP = np.array([0.0, 0.0, 1.0])


@pytest.mark.parametrize("elevation_deg", [0.0, 30.0, -20.0])
def test_trunk_exit_of_a_line_through_the_trunk_axis(elevation_deg):
    e = np.radians(elevation_deg)
    axis = np.array([np.cos(e), 0.0, np.sin(e)])
    point = np.array([0.0, 0.0, 1.0]) + 0.08 * axis  # 8 cm out along the axis from the trunk's centre line
    t = trunk_exit(point, axis, np.zeros(3), UP, 0.03)
    assert t == pytest.approx(0.03 / np.cos(e) - 0.08)  # the surface is r / sin(angle to the trunk) out


def test_trunk_exit_of_a_line_beside_the_trunk_and_along_it():
    beside = trunk_exit(np.array([0.1, 0.05, 0.5]), np.array([1.0, 0, 0]), np.zeros(3), UP, 0.03)
    assert beside == pytest.approx(-0.1)  # misses the trunk: its closest approach
    assert trunk_exit(np.array([0.1, 0, 0.5]), UP, np.zeros(3), UP, 0.03) == 0.0


def test_the_stack_is_cut_and_interpolated_at_the_offset():
    s = np.arange(0.0, 0.2, 0.01)
    centres = np.column_stack([0.04 + s, np.zeros_like(s), np.full_like(s, 1.0)])  # starts 1 cm off a 3 cm trunk
    radii = 0.012 - 0.01 * s
    axis = np.array([1.0, 0, 0])
    out_c, out_r = start_at_offset(centres, radii, axis, trunk_exit(centres[0], axis, np.zeros(3), UP, 0.03))
    assert out_c[0, 0] == pytest.approx(0.03 + MEASURE_OFFSET_M)
    assert out_r[0] == pytest.approx(0.012 - 0.01 * 0.015)
    assert np.all(out_c[1:, 0] > out_c[0, 0]) and len(out_r) == len(out_c) == len(s) - 1  # two dropped, one added


def test_a_stack_that_starts_beyond_the_offset_is_kept():
    centres = np.column_stack([np.linspace(0.07, 0.2, 8), np.zeros(8), np.ones(8)])
    radii = np.full(8, 0.01)
    axis = np.array([1.0, 0, 0])
    out_c, out_r = start_at_offset(centres, radii, axis, trunk_exit(centres[0], axis, np.zeros(3), UP, 0.03))
    assert out_c is centres and out_r is radii


def test_trunk_at_height_follows_a_leaning_trunk():
    z = np.linspace(0.0, 1.0, 21)
    centres = np.column_stack([0.2 * z, np.zeros_like(z), z])
    point, axis, radius = trunk_at_height(centres, np.linspace(0.04, 0.02, 21), 0.5)
    assert point == pytest.approx([0.1, 0.0, 0.5])
    assert axis == pytest.approx(np.array([0.2, 0.0, 1.0]) / np.hypot(0.2, 1.0))
    assert radius == pytest.approx(0.03)
