"""The pipeline from Python: callbacks, stopping, checkpoints and resume, the GIL, policies, and
bitwise agreement with sdv_train."""
import os
import signal
import subprocess
import threading
import time

import numpy as np
import pytest

import sdv
from conftest import TINY


def trained(data, config, path=None):
    run = sdv.Pipeline(config, data, env="toy-continuous")
    run.train()
    if path:
        run.save_policy(path)
    return run


def test_callbacks_see_every_row(toy_data, tiny_config):
    models, epochs = [], []
    run = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous")
    assert run.train_models(models.append) and run.train_policy(epochs.append)
    assert [r["step"] for r in models] == [100, 200]
    assert [r["epoch"] for r in epochs] == [1, 2] and all(r["evaluated"] for r in epochs)
    assert run.report["eval_scores"] == [r["normalised_score"] for r in epochs]
    assert np.isfinite(run.report["final_score"])


def test_same_seed_same_run_and_another_seed_another(toy_data, tiny_config, tmp_path):
    a, b = str(tmp_path / "a.bin"), str(tmp_path / "b.bin")
    trained(toy_data, tiny_config, a)
    trained(toy_data, tiny_config, b)
    assert open(a, "rb").read() == open(b, "rb").read()
    tiny_config.seed = 1
    trained(toy_data, tiny_config, b)
    assert open(a, "rb").read() != open(b, "rb").read()


def test_callback_returning_false_stops_and_resume_is_bitwise(toy_data, tmp_path):
    config = sdv.Config("toy-continuous", **dict(TINY, epochs=4))
    whole = str(tmp_path / "whole.bin")
    trained(toy_data, config, whole)

    ckpt = str(tmp_path / "ckpt.bin")
    first = sdv.Pipeline(config, toy_data, env="toy-continuous")
    first.set_checkpointing(ckpt, every=1000)
    assert first.train_models()
    assert first.train_policy(lambda row: row["epoch"] < 2) is False  # stops after epoch 2
    assert first.epochs_done == 2 and os.path.exists(ckpt)
    del first

    second = sdv.Pipeline(config, toy_data, env="toy-continuous")
    assert second.resume(ckpt) == ckpt and second.epochs_done == 2
    assert second.train_policy()
    resumed = str(tmp_path / "resumed.bin")
    second.save_policy(resumed)
    assert open(resumed, "rb").read() == open(whole, "rb").read()


@pytest.mark.parametrize("to_this_thread", [True, False])
def test_ctrl_c_saves_the_checkpoint_and_raises(toy_data, tmp_path, to_this_thread):
    """SIGINT while training, sent to the training thread itself or to the process: held back while
    sdv computes (a handler inside oneDNN's gemm:jit code corrupts the heap) and let through between
    steps, so Python's handler still raises KeyboardInterrupt soon, with the checkpoint saved."""
    config = sdv.Config("toy-continuous", **dict(TINY, model_steps=500000, log_every=500000))
    run = sdv.Pipeline(config, toy_data, env="toy-continuous")
    ckpt = str(tmp_path / "ckpt.bin")
    run.set_checkpointing(ckpt, every=500000)
    me = threading.get_ident()

    def interrupt():
        if to_this_thread:
            signal.pthread_kill(me, signal.SIGINT)
        else:
            os.kill(os.getpid(), signal.SIGINT)
    timer = threading.Timer(1.0, interrupt)
    t0 = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        run.train_models()
    timer.join()
    assert 0 < run.model_steps_done < 500000, "stopped where the signal came, not at the end"
    assert time.monotonic() - t0 < 20
    again = sdv.Pipeline(config, toy_data, env="toy-continuous")
    assert again.resume(ckpt) == ckpt and again.model_steps_done == run.model_steps_done


def test_callback_exceptions_propagate(toy_data, tiny_config):
    run = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous")

    def boom(row):
        raise KeyError("from the callback")
    with pytest.raises(KeyError, match="from the callback"):
        run.train_models(boom)
    assert run.model_steps_done == 100  # the run is intact and continues
    assert run.train_models()


def test_gil_is_released_while_training(toy_data):
    config = sdv.Config("toy-continuous", **dict(TINY, model_steps=1500, log_every=1500))
    run = sdv.Pipeline(config, toy_data, env="toy-continuous")
    ticks, done = [0], threading.Event()

    def count():
        while not done.is_set():
            ticks[0] += 1

    t = threading.Thread(target=count)
    t.start()
    before = [0]
    run.train_models(lambda row: before.__setitem__(0, ticks[0]))
    done.set()
    t.join()
    assert before[0] > 1000  # the Python thread ran during phase 1


def test_python_termination_and_bad_shapes(toy_data, tiny_config):
    calls = []

    def never(obs, act, next_obs):
        calls.append(obs.shape)
        return np.zeros(len(obs), bool)
    run = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous", termination=never)
    run.train()
    assert calls and calls[0][1] == 1
    bad = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous", termination=lambda o, a, n: np.zeros(3))
    bad.train_models()
    with pytest.raises(ValueError, match=r"termination.*\(100,\).*shape \(3,\)"):
        bad.train_policy()
    with pytest.raises(ValueError, match="termination must be callable"):
        sdv.Pipeline(tiny_config, toy_data, env="toy-continuous", termination=3)


def test_pipeline_refuses_mismatched_env(toy_data, tiny_config):
    with pytest.raises(ValueError, match="dimensions"):
        sdv.Pipeline(tiny_config, toy_data, env="pendulum")


def test_policy_act_batched_and_single(toy_data, tiny_config, tmp_path):
    path = str(tmp_path / "policy.bin")
    run = trained(toy_data, tiny_config, path)
    policy = sdv.Policy.load(path)
    assert (policy.obs_dim, policy.act_dim) == (1, 1)
    obs = np.linspace(-1, 1, 300, dtype=np.float32).reshape(300, 1)
    batch = policy.act(obs)
    assert batch.shape == (300, 1) and batch.dtype == np.float32 and np.all(np.abs(batch) <= 1)
    # One column alone may take another GEMM path than inside a batch: equal up to rounding.
    np.testing.assert_allclose(policy.act(obs[7]), batch[7], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(policy.act(obs.astype(np.float64)), batch)
    np.testing.assert_array_equal(run.policy().act(obs), batch)
    assert policy.act(np.zeros((0, 1), np.float32)).shape == (0, 1)
    noisy = policy.act(obs, deterministic=False)
    assert not np.array_equal(noisy, batch) and np.all(np.abs(noisy) <= 1)


def test_policy_act_bad_input(toy_data, tiny_config, tmp_path):
    policy = trained(toy_data, tiny_config).policy()
    with pytest.raises(ValueError, match="obs.*wrong dtype.*float32 or float64.*int64"):
        policy.act(np.zeros((4, 1), np.int64))
    with pytest.raises(ValueError, match=r"obs.*wrong shape.*\(N, 1\).*\(4, 2\)"):
        policy.act(np.zeros((4, 2), np.float32))
    with pytest.raises(ValueError, match="obs.*C-contiguous.*non-contiguous"):
        policy.act(np.zeros((4, 2), np.float32)[:, :1])
    x = np.zeros((4, 1), np.float32)
    x[2, 0] = np.inf
    with pytest.raises(ValueError, match="obs.*non-finite.*row 2, column 0"):
        policy.act(x)
    with pytest.raises(ValueError, match="obs.*numpy.ndarray"):
        policy.act([[0.0]])


def test_policy_load_bad_files(tmp_path):
    with pytest.raises(sdv.IoError, match="cannot open|No such|not found"):
        sdv.Policy.load(str(tmp_path / "missing.bin"))
    junk = tmp_path / "junk.bin"
    junk.write_bytes(b"not a policy at all, just bytes")
    with pytest.raises(sdv.IoError, match="junk.bin"):
        sdv.Policy.load(str(junk))


def test_models_file_is_not_a_policy(toy_data, tiny_config, tmp_path):
    run = trained(toy_data, tiny_config)
    models = str(tmp_path / "models.bin")
    run.save_models(models)
    with pytest.raises(sdv.IoError, match="not a policy file.*sdv_models"):
        sdv.Policy.load(models)
    again = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous")
    again.use_models(models)
    assert again.model_steps_done == tiny_config.model_steps
    # The file records the reward scale its transition model learnt: another scale is refused.
    other = sdv.Config("toy-continuous", **TINY, reward_scaling="fixed", reward_scale=0.25)
    elsewhere = sdv.Pipeline(other, toy_data, env="toy-continuous")
    with pytest.raises(ValueError, match=r"another scale.*expected reward scale 0\.25.*got reward scale"):
        elsewhere.use_models(models)
    assert elsewhere.model_steps_done == 0


SDV_TRAIN = os.path.join(os.environ.get("SDV_BUILD_DIR", "build"), "examples", "sdv_train")


@pytest.mark.skipif(not (sdv.has_hdf5 and os.path.exists(SDV_TRAIN)), reason="needs sdv_train with HDF5")
def test_bitwise_identical_to_sdv_train(toy_data, tmp_path):
    """The same dataset file, preset, settings, seed and one thread: sdv_train's policy.bin and the
    Python run's are the same bytes."""
    data = str(tmp_path / "toy.hdf5")
    toy_data.save_d4rl(data)
    flags = {"model-steps": 200, "epochs": 2, "steps-per-epoch": 50, "rollout-batch": 100, "batch-size": 32,
             "eval-episodes": 2, "t-width": 16, "g-width": 16, "value-width": 16, "sac-width": 16,
             "model-buffer": 1000, "variant": "sdv-b"}
    out = tmp_path / "cpp"
    cmd = [SDV_TRAIN, "--env", "toy-continuous", "--dataset", data, "--preset", "toy-continuous",
           "--seeds", "3", "--threads", "1", "--out", str(out)]
    for k, v in flags.items():
        cmd += ["--" + k, str(v)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    config = sdv.Config("toy-continuous", seed=3, **{k.replace("-", "_"): v for k, v in flags.items()})
    run = sdv.Pipeline(config, sdv.load_d4rl(data), env="toy-continuous")
    run.train()
    mine = str(tmp_path / "policy.bin")
    run.save_policy(mine)
    assert open(mine, "rb").read() == (out / "seed3" / "policy.bin").read_bytes()


def test_reentrant_training_is_refused(toy_data, tiny_config):
    run = sdv.Pipeline(tiny_config, toy_data, env="toy-continuous")
    with pytest.raises(ValueError, match="already training"):
        run.train_models(lambda row: run.train_models())
    assert run.train_models()  # and the pipeline still works
