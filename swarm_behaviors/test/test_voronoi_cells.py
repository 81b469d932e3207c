"""Bounded Voronoi cells and centroids (the geometry of Deploy) against brute-force sampling."""
import numpy as np

from swarm_behaviors.voronoi import voronoi_cells, voronoi_centroids

BOUNDS = (-2.0, -2.0, 2.0, 2.0)


def test_centroids_match_a_dense_nearest_site_sampling():
    rng = np.random.default_rng(3)
    sites = rng.uniform(-1.9, 1.9, size=(3, 6, 2))
    got = voronoi_centroids(sites, BOUNDS)
    g = np.stack(np.meshgrid(np.linspace(-2, 2, 801), np.linspace(-2, 2, 801)), -1).reshape(-1, 2)
    for e in range(3):
        owner = ((g[:, None] - sites[e][None]) ** 2).sum(-1).argmin(1)
        expected = np.array([g[owner == i].mean(0) for i in range(6)])
        assert np.abs(got[e] - expected).max() < 0.01


def test_cells_tile_the_arena():
    sites = np.random.default_rng(4).uniform(-2, 2, size=(2, 5, 2))
    verts, count = voronoi_cells(sites, BOUNDS)
    for e in range(2):
        area = 0.0
        for i in range(5):
            p = verts[e, i, : count[e, i]]
            x, y = p[:, 0], p[:, 1]
            area += 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        assert abs(area - 16.0) < 1e-9


def test_symmetric_and_degenerate_cases():
    one = voronoi_centroids(np.array([[[1.0, 1.0]]]), BOUNDS)
    assert np.allclose(one, 0.0)  # a lone robot's cell is the whole arena
    two = voronoi_centroids(np.array([[[-0.5, 0.0], [0.5, 0.0]]]), BOUNDS)
    assert np.allclose(two, [[[-1.0, 0.0], [1.0, 0.0]]])
    same = voronoi_centroids(np.array([[[0.3, 0.3], [0.3, 0.3], [-1.0, -1.0]]]), BOUNDS)
    assert np.allclose(same[0, 0], same[0, 1]) and np.isfinite(same).all()
    other = voronoi_centroids(np.array([[[0.0, 0.0], [1.0, 0.0]]]), (0.0, -1.0, 4.0, 1.0))
    assert np.allclose(other, [[[0.25, 0.0], [2.25, 0.0]]])
