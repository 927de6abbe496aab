"""Experiment 1 (Table 4) through the real server: the camera measures the six objects,
``GET /operators`` picks each one's grasp operator (exact or by similarity, from the
measured sizes), and the chosen primitive really holds the object in pybullet."""

from __future__ import annotations

from pathlib import Path

from artprof import Prolog
from artprof_bridge.experiment1 import run_experiment1
from artprof_bridge.paper import paper_results

PNG = b"\x89PNG\r\n\x1a\n"


def test_table4_selections_and_grasps(client: Prolog, tmp_path: Path) -> None:
    result = run_experiment1(client, heatmap=tmp_path / "sim.png")
    expected = paper_results()["experiment1"]["operators"]
    chosen = {s.body: s.operator for s in result.selections}
    assert chosen == {body: row["operator"] for body, row in expected.items()}
    for s in result.selections:
        assert s.exact == expected[s.body]["exact"], s
        assert s.grasp_held, (s.body, s.reason)
        assert (s.similarity == 1.0) == s.exact
        # the server ranked the *detected individual*, whose sizes the camera measured
        measured = client.all_solutions(f"object_size('{s.iri}', L, W, H)")
        assert measured and all(measured[0][k] > 0 for k in "LWH")
    assert result.ok
    assert (tmp_path / "sim.png").read_bytes()[:8] == PNG


def test_similarity_matrix_is_symmetric_and_highest_on_the_diagonal(client: Prolog) -> None:
    result = run_experiment1(client)
    m = result.matrix
    n = len(result.labels)
    assert n == 6
    for i in range(n):
        # Eq. 1's sigmoid never reaches 1: an object is most similar to itself, ~0.998
        assert m[i][i] > 0.99 and m[i][i] == max(m[i])
        for j in range(n):
            assert abs(m[i][j] - m[j][i]) < 1e-9
            assert 0.0 <= m[i][j] <= 1.0
    by = {label: i for i, label in enumerate(result.labels)}
    # the pairs Table 4 relies on are each object's most similar other object
    for a, b in (("Apple", "Orange"), ("Waterbottle", "Cup"), ("Watermelon", "Football")):
        row = [v for j, v in enumerate(m[by[a]]) if j != by[a]]
        assert m[by[a]][by[b]] == max(row), (a, b, m[by[a]])
