"""D4RL and Minari HDF5 files, written here with h5py in each project's exact layout."""
import json
import os

import numpy as np
import pytest

import sdv
from conftest import arrays

h5py = pytest.importorskip("h5py")
pytestmark = pytest.mark.skipif(not sdv.has_hdf5, reason="sdv built without HDF5")


def test_d4rl_save_and_load_round_trip(tmp_path):
    a = arrays(dtype=np.float32)
    d = sdv.Dataset(**a, env="toy", kind="test")
    path = str(tmp_path / "d.hdf5")
    d.save_d4rl(path)
    with h5py.File(path) as f:  # D4RL's layout: rows are transitions
        assert f["observations"].shape == (6, 3) and f["terminals"].dtype == bool
    back = sdv.load_d4rl(path)
    np.testing.assert_array_equal(back.observations, d.observations)
    np.testing.assert_array_equal(back.timeouts, d.timeouts)
    assert back.metadata["env"] == "toy" and back.metadata["kind"] == "test"
    assert np.isnan(d.metadata["data_score"]) and d.metadata["checksum"] == ""
    with h5py.File(path) as f:  # the checksum written is the one read back
        assert back.metadata["checksum"] == f["metadata/checksum"][()].decode()
    assert back.metadata["checksum"].startswith("fnv1a64:") and np.isnan(back.metadata["target_score"])
    with h5py.File(path, "a") as f:  # scores are metadata beside the data (outside its checksum)
        f["metadata/data_score"] = 38.5
    assert sdv.load_d4rl(path).metadata["data_score"] == 38.5
    assert sdv.load_dataset(path).obs_dim == 3


def test_dataset_scores_from_the_constructor_round_trip(tmp_path):
    a = arrays(dtype=np.float32)
    d = sdv.Dataset(**a, env="toy", kind="test", behavior_score=44.1, data_score=43.5, target_score=44.3, seed=7)
    m = d.metadata
    assert (m["behavior_score"], m["data_score"], m["target_score"], m["seed"]) == (44.1, 43.5, 44.3, 7)
    path = str(tmp_path / "s.hdf5")
    d.save_d4rl(path)
    back = sdv.load_d4rl(path).metadata
    assert (back["behavior_score"], back["data_score"], back["target_score"], back["seed"]) == (44.1, 43.5, 44.3, 7)
    assert back["checksum"].startswith("fnv1a64:")
    with pytest.raises(sdv.InvalidArgument, match="data_score.*infinite.*got inf"):
        sdv.Dataset(**a, data_score=float("inf"))
    with pytest.raises(TypeError):  # keyword-only: a positional score would be easy to misplace
        sdv.Dataset(*a.values(), 1.0, "toy", "test", 44.1)


def test_d4rl_bad_file_names_file_and_key(tmp_path):
    path = str(tmp_path / "bad.hdf5")
    with h5py.File(path, "w") as f:
        f["observations"] = np.zeros((4, 2), np.float32)
        f["actions"] = np.zeros((4, 1), np.float32)
        f["rewards"] = np.zeros(3, np.float32)
        f["terminals"] = np.zeros(4, bool)
    with pytest.raises(sdv.IoError) as e:
        sdv.load_d4rl(path)
    assert path in str(e.value) and "'rewards'" in str(e.value) and "3 rows" in str(e.value)
    with pytest.raises(OSError, match="file not found"):
        sdv.load_d4rl(str(tmp_path / "missing.hdf5"))


def write_minari(root, episodes, obs_dtype=np.float64, layout=None):
    """A Minari dataset directory as Minari's HDF5Storage writes it (minari/dataset/_storages/
    hdf5_storage.py): <root>/data/main_data.hdf5 with groups episode_{id} holding observations
    (T + 1 rows), actions, rewards, terminations, truncations (bool), attributes id, seed,
    total_steps, and metadata.json beside data/."""
    os.makedirs(root / "data", exist_ok=True)
    with h5py.File(root / "data" / "main_data.hdf5", "w", track_order=True) as f:
        for i, ep in enumerate(episodes):
            g = f.create_group(f"episode_{i}")
            g.attrs["id"] = i
            g.attrs["seed"] = 100 + i
            g.attrs["total_steps"] = len(ep["rewards"])
            for key, value in ep.items():
                if isinstance(value, dict):  # Dict spaces are nested groups
                    sub = g.create_group(key)
                    for k, v in value.items():
                        sub.create_dataset(k, data=v, chunks=True, maxshape=(None, *np.shape(v)[1:]))
                    continue
                v = np.asarray(value)
                g.create_dataset(key, data=v.astype(obs_dtype) if key == "observations" else v,
                                 chunks=True, maxshape=(None, *v.shape[1:]))
            if layout:
                layout(g, i)
        f.attrs["total_episodes"] = len(episodes)
    (root / "metadata.json").write_text(json.dumps({"dataset_id": "test/toy-v0", "total_episodes": len(episodes)}))
    return root


def episode(T, obs_dim=3, act_dim=2, terminated=False, truncated=False, seed=0):
    rng = np.random.default_rng(seed)
    term = np.zeros(T, bool)
    trunc = np.zeros(T, bool)
    term[-1] = terminated
    trunc[-1] = truncated
    return {"observations": rng.standard_normal((T + 1, obs_dim)),
            "actions": rng.uniform(-1, 1, (T, act_dim)).astype(np.float32),
            "rewards": rng.standard_normal(T), "terminations": term, "truncations": trunc,
            "infos": {"success": np.zeros(T + 1, bool)}}


def test_minari_episodes_become_transitions(tmp_path):
    eps = [episode(4, terminated=True, seed=1), episode(3, truncated=True, seed=2), episode(5, seed=3)]
    root = write_minari(tmp_path / "toy-v0", eps)
    for path in [root, root / "data", root / "data" / "main_data.hdf5"]:
        d = sdv.load_minari(str(path))
        assert len(d) == 12 and d.obs_dim == 3 and d.act_dim == 2
    begin = 0
    for ep in eps:
        T = len(ep["rewards"])
        np.testing.assert_array_equal(d.observations[begin:begin + T], ep["observations"][:-1])
        np.testing.assert_array_equal(d.next_observations[begin:begin + T], ep["observations"][1:])
        np.testing.assert_array_equal(d.actions[begin:begin + T], ep["actions"].astype(np.float64))
        np.testing.assert_array_equal(d.rewards[begin:begin + T], ep["rewards"])
        begin += T
    np.testing.assert_array_equal(np.flatnonzero(d.terminals), [3])
    # The truncated episode's last step, and the last step of the episode that just stops.
    np.testing.assert_array_equal(np.flatnonzero(d.timeouts), [6, 11])
    assert d.episodes() == [(0, 4), (4, 7), (7, 12)]
    assert sdv.load_dataset(str(root)).metadata["kind"] == "minari"


def test_minari_episodes_are_read_in_id_order(tmp_path):
    eps = [episode(2, seed=s) for s in range(12)]  # episode_10 sorts before episode_2 by name
    d = sdv.load_minari(str(write_minari(tmp_path / "m", eps)))
    np.testing.assert_array_equal(d.observations[2 * 10], eps[10]["observations"][0])


def expect_minari_error(tmp_path, eps, *words, layout=None):
    root = write_minari(tmp_path / "bad", eps, layout=layout)
    with pytest.raises(sdv.IoError) as e:
        sdv.load_minari(str(root))
    text = str(e.value)
    assert str(root / "data" / "main_data.hdf5") in text, text
    for w in words:
        assert w in text, text
    return text


def test_minari_observations_must_be_one_longer(tmp_path):
    ep = episode(4)
    ep["observations"] = ep["observations"][:-1]
    expect_minari_error(tmp_path, [ep], "episode_0/observations", "5 rows", "got 4 rows")


def test_minari_missing_key(tmp_path):
    ep = episode(4)
    del ep["truncations"]
    expect_minari_error(tmp_path, [episode(3), ep], "episode_1/truncations")


def test_minari_non_sequential_ids(tmp_path):
    def rename(g, i):
        if i == 1:
            g.file.move("episode_1", "episode_7")
    expect_minari_error(tmp_path, [episode(3), episode(3, seed=1)], "episode_1", "missing", layout=rename)


def test_minari_nan_names_key_and_row(tmp_path):
    ep = episode(4)
    ep["rewards"][2] = np.nan
    expect_minari_error(tmp_path, [ep], "episode_0/rewards", "row 2", "nan")


def test_minari_bad_flags_and_lengths(tmp_path):
    ep = episode(4)
    ep["terminations"] = np.array([0, 3, 0, 0], np.int8)
    expect_minari_error(tmp_path, [ep], "episode_0/terminations", "row 1", "0 or 1")
    ep = episode(4)
    ep["rewards"] = ep["rewards"][:3]
    expect_minari_error(tmp_path / "2", [ep], "episode_0/rewards", "3 rows", "4 rows")


def test_minari_width_changes_between_episodes(tmp_path):
    expect_minari_error(tmp_path, [episode(3), episode(3, obs_dim=4)], "episode_1/observations", "3 columns")


def test_minari_dict_space_is_refused_by_key(tmp_path):
    ep = episode(3)
    ep["observations"] = {"achieved_goal": np.zeros((4, 2)), "observation": np.zeros((4, 5))}
    expect_minari_error(tmp_path, [ep], "episode_0/observations", "group")


def test_minari_not_a_dataset(tmp_path):
    with pytest.raises(sdv.IoError, match="no Minari data"):
        sdv.load_minari(str(tmp_path))
    path = tmp_path / "empty.hdf5"
    with h5py.File(path, "w") as f:
        f["x"] = 1
    with pytest.raises(sdv.IoError, match="no episodes"):
        sdv.load_minari(str(path))


def program(name):
    return os.path.join(os.environ.get("SDV_BUILD_DIR", "build"), "examples", name)


@pytest.mark.skipif(not os.path.exists(program("sdv_dataset_info")), reason="needs sdv_dataset_info")
def test_cpp_programs_read_minari(tmp_path):
    """sdv_dataset_info and sdv_train --dataset recognise a Minari dataset directory."""
    import subprocess
    root = write_minari(tmp_path / "toy-v0", [episode(4, obs_dim=1, act_dim=1, terminated=True, seed=s)
                                              for s in range(3)])
    out = subprocess.run([program("sdv_dataset_info"), str(root), "--json"], check=True,
                         capture_output=True, text=True).stdout
    info = json.loads(out)
    assert info["transitions"] == 12 and info["episodes"] == 3
    bad = write_minari(tmp_path / "bad", [dict(episode(4), observations=np.zeros((4, 3)))])
    r = subprocess.run([program("sdv_dataset_info"), str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "episode_0/observations" in r.stderr and "5 rows" in r.stderr
    if os.path.exists(program("sdv_train")):
        r = subprocess.run([program("sdv_train"), "--env", "toy-continuous", "--preset", "toy-continuous",
                            "--dataset", str(root), "--model-steps", "50", "--epochs", "1",
                            "--steps-per-epoch", "10", "--rollout-batch", "10", "--batch-size", "8",
                            "--eval-episodes", "1", "--out", str(tmp_path / "run")],
                           capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert "12 transitions" in r.stdout
