"""The 3D preview: a deterministic PNG that shows the plate where the plate is."""

import time

import matplotlib.image
import networkx as nx
import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from fixtures.preview import (
    PIN_COLOUR,
    PLATE_COLOUR,
    _topological,
    preview_pixels,
    project,
    render_preview,
    shade,
)

SIZE = (1200, 900)


@pytest.fixture(scope="module")
def picture(default_plan, default_fixture, tmp_path_factory):
    path = tmp_path_factory.mktemp("preview") / "preview.png"
    t0 = time.monotonic()
    render_preview(default_fixture, default_plan, path, size_px=SIZE)
    return path, time.monotonic() - t0


def _image(path) -> np.ndarray:
    return (matplotlib.image.imread(path)[:, :, :3] * 255).round().astype(int)


def test_png_exists_with_the_asked_size_and_is_not_blank(picture):
    path, _ = picture
    image = _image(path)
    assert image.shape == (SIZE[1], SIZE[0], 3)
    white = (image == 255).all(axis=2).mean()
    assert 0.1 < white < 0.9, "the picture is empty or has no background"
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50, "no shading"


def test_corner_is_background(picture):
    image = _image(picture[0])
    assert (image[2, 2] == 255).all() and (image[-3, -3] == 255).all()


def _silhouettes(plan, fixture) -> list[shapely.Geometry]:
    """Screen outlines of the prisms standing on the plate, parts then pins: their bottom
    and top footprints projected, the hull (the parts and pins here are convex)."""
    t = fixture.options.plate_thickness
    prisms = [(shapely.Polygon(o.vertices), o.height) for o in plan.objects]
    prisms += [(shapely.Point(p.center).buffer(p.radius), p.z[1] - t) for p in fixture.pins]
    out = []
    for footprint, height in prisms:
        ring = np.asarray(footprint.exterior.coords)
        both = np.vstack([np.column_stack([ring, np.full(len(ring), z)])
                          for z in (t, t + height)])
        out.append(shapely.MultiPoint(project(both)).convex_hull)
    return out


def _visible_plate_point(plan, fixture) -> np.ndarray:
    """A point of the plate's top that no part or pin hides, the farthest on screen from
    every silhouette of a prism standing on the plate, so that no edge's antialiasing
    reaches it."""
    t = fixture.options.plate_thickness
    hidden = shapely.union_all(_silhouettes(plan, fixture)).buffer(1.0)
    top = fixture.outline.buffer(-2.0)
    grid = shapely.points(np.stack(np.meshgrid(*[np.linspace(a, b, 80) for a, b in zip(
        top.bounds[:2], top.bounds[2:], strict=True)]), axis=-1).reshape(-1, 2))
    grid = grid[shapely.contains(top, grid)]
    screen = shapely.points(project(np.column_stack([shapely.get_coordinates(grid),
                                                     np.full(len(grid), t)])))
    seen = ~shapely.intersects(hidden, screen)
    assert seen.any(), "no plate seen between the parts"
    best = grid[seen][np.argmax(shapely.distance(hidden, screen[seen]))]
    return np.array([best.x, best.y, t])


def test_plate_colour_where_the_plate_is(picture, default_plan, default_fixture):
    point = _visible_plate_point(default_plan, default_fixture)
    col, row = preview_pixels(default_fixture, default_plan, point, size_px=SIZE)[0]
    # the median of a 7 px window: an edge's antialiasing may reach a pixel or two
    r, c = round(row), round(col)
    pixel = np.median(_image(picture[0])[r - 3:r + 4, c - 3:c + 4].reshape(-1, 3), axis=0)
    expected = np.round(255 * np.array(shade(PLATE_COLOUR, np.array([0.0, 0.0, 1.0]))))
    assert np.abs(pixel - expected).max() <= 3, (pixel, expected)


def test_pin_colour_on_a_pin_top(picture, default_plan, default_fixture):
    """The pins are drawn in their colour, lit from above on their tops: at the middle of
    the top that stands farthest from every part's and every other pin's silhouette."""
    outlines = _silhouettes(default_plan, default_fixture)
    parts = len(default_plan.objects)
    tops = np.array([[*p.center, p.z[1]] for p in default_fixture.pins])
    screen = project(tops)
    room = [shapely.distance(shapely.union_all(outlines[:parts + k] + outlines[parts + k + 1:]),
                             shapely.Point(xy)) for k, xy in enumerate(screen)]
    k = int(np.argmax(room))
    assert room[k] > 1.0, "every pin's top is behind a part or another pin"
    col, row = preview_pixels(default_fixture, default_plan, tops[k], size_px=SIZE)[0]
    r, c = round(row), round(col)
    pixel = np.median(_image(picture[0])[r - 2:r + 3, c - 2:c + 3].reshape(-1, 3), axis=0)
    expected = np.round(255 * np.array(shade(PIN_COLOUR, np.array([0.0, 0.0, 1.0]))))
    assert np.abs(pixel - expected).max() <= 3, (pixel, expected)


def test_png_has_no_metadata(picture):
    """Only the image's own chunks: no software version or date, which would differ
    between runs or machines."""
    data, chunks, at = picture[0].read_bytes(), [], 8
    while at < len(data):
        length = int.from_bytes(data[at:at + 4], "big")
        chunks.append(data[at + 4:at + 8])
        at += 12 + length
    assert set(chunks) == {b"IHDR", b"IDAT", b"IEND"}, chunks


def test_same_plan_gives_identical_png(picture, default_plan, default_fixture, tmp_path):
    render_preview(default_fixture, default_plan, tmp_path / "again.png", size_px=SIZE)
    assert (tmp_path / "again.png").read_bytes() == picture[0].read_bytes()


def test_preview_is_quick(picture):
    # well under a second on a laptop; a loose bound against a slow shared runner
    assert picture[1] < 3.0


@settings(max_examples=60, deadline=None)
@given(n=st.integers(1, 12), data=st.data())
def test_drawing_order_is_networkxs_lexicographic_topological_sort(n, data):
    """The prisms' order: a topological order taking the nearest-behind (least key) free
    prism first, as networkx's lexicographical_topological_sort gives it; ``None`` on a
    cycle, where networkx raises."""
    edges = data.draw(st.sets(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1))
                              .filter(lambda e: e[0] != e[1]), max_size=2 * n))
    key = data.draw(st.lists(st.sampled_from([0.0, 1.0, 2.5, -3.0]), min_size=n, max_size=n))
    after = [set() for _ in range(n)]
    for a, b in edges:
        after[a].add(b)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))  # networkx breaks ties by the order nodes were added
    graph.add_edges_from(edges)
    ours = _topological(after, key=key)
    if nx.is_directed_acyclic_graph(graph):
        assert ours == list(nx.lexicographical_topological_sort(graph, key=key.__getitem__))
    else:
        assert ours is None
