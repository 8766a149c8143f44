"""Layer 2: the policy's parts -- its observation, the query-feature table, the network of every model on a
batch from the real (tiny) env, and the recurrent core's episode resets."""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
import pytest
import torch

from objdis.config import load_config
from objdis.policy.models import MODEL_VECTORS, ModelSpec
from objdis.policy.network import ActorCritic, RecurrentCore
from objdis.policy.observation import area_resize, max_pool_mask
from objdis.policy.query_features import bank_fingerprint, load_or_compute
from objdis.task.env import EnvConfig
from objdis.task.queries import QueryBank
from objdis.train.env_stack import EnvStack

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def batch(tiny_tasks, stand_in_queries):
    """Observations of 3 steps of the tiny env through the policy's stack, as [T=3, N=1, ...] tensors."""
    stack = EnvStack(EnvConfig(kitchen_size="tiny", width=64, height=64, dataset_dir=str(tiny_tasks), query_size=64),
                     str(stand_in_queries), image_size=64)
    env = stack.build(0)
    try:
        obs, info = env.reset(seed=3)
        steps = [obs]
        for _ in range(2):
            obs, *_ = env.step(info["expert_action"])
            steps.append(obs)
        rows = env.unwrapped.query_rows()
        query_image = env.unwrapped.sensors[[s.name for s in env.unwrapped.sensors].index("query_source")].image
    finally:
        env.close()
    stacked = {k: torch.from_numpy(np.stack([o[k] for o in steps]))[:, None] for k in steps[0]}
    return stacked, rows, query_image


def test_max_pooling_keeps_a_three_pixel_object_that_area_averaging_loses():
    mask = np.zeros((224, 224), np.uint8)
    mask[100, 100:103] = 1
    assert max_pool_mask(mask, 64).sum() >= 1
    assert (area_resize(mask.astype(np.float32), 64) >= 0.5).sum() == 0
    assert max_pool_mask(mask, 224).sum() == 3  # same size: unchanged


def test_policy_observation_keys_shapes_and_query_row(batch, stand_in_queries):
    obs, rows, query_image = batch
    assert obs["rgb"].shape == (3, 1, 3, 64, 64) and obs["rgb"].dtype == torch.uint8
    assert obs["depth"].shape == (3, 1, 1, 64, 64) and obs["mask"].shape == (3, 1, 1, 64, 64)
    assert obs["location"].shape == (3, 1, 3) and obs["pose"].shape == (3, 1, 6) and obs["gps"].shape == (3, 1, 3)
    assert int(obs["pickup"][0, 0, 0]) == 0 and int(obs["query"][0, 0, 0]) == rows["source"]
    bank = QueryBank(stand_in_queries)
    category, k = bank.entries()[rows["source"]]
    np.testing.assert_array_equal(bank.image(category, k), query_image)  # the row is the image the env drew


def test_query_table_is_cached_and_tied_to_its_bank(stand_in_queries):
    a = load_or_compute(stand_in_queries, "random")
    assert (stand_in_queries / "features" / f"{a['tag']}.pt").is_file()
    b = load_or_compute(stand_in_queries, "random")
    assert torch.equal(a["features"], b["features"]) and a["features"].shape == (12, 512)
    assert a["bank"] == bank_fingerprint(QueryBank(stand_in_queries))
    # different images give different features (the trunk is not constant)
    assert (a["features"][0] - a["features"][5]).abs().max() > 1e-3
    with pytest.raises(FileNotFoundError, match="train-seg"):
        load_or_compute(stand_in_queries, "segmenter", str(stand_in_queries / "no-model.pt"))


def test_a_table_file_gives_the_same_features_and_tag_and_refuses_another_bank(stand_in_queries, tmp_path):
    """policy.query_extractor=table: a cached table read from its file (the tag it was made with, so a run that
    resumes or starts from a policy of those features accepts it); a missing, foreign or other-bank file is one
    line saying what to do."""
    import io

    from objdis.cli.main import main

    made = load_or_compute(stand_in_queries, "random")
    path = stand_in_queries / "features" / f"{made['tag']}.pt"
    read = load_or_compute(stand_in_queries, "table", table=path)
    assert read["tag"] == made["tag"] and torch.equal(read["features"], made["features"])
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_or_compute(stand_in_queries, "table", table=tmp_path / "none.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a table")
    with pytest.raises(ValueError, match="not a readable table"):
        load_or_compute(stand_in_queries, "table", table=tmp_path / "junk.pt")
    other = torch.load(path, weights_only=True)
    other["bank"] = "0" * 16
    buf = io.BytesIO()
    torch.save(other, buf)
    (tmp_path / "other.pt").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match="another query bank"):
        load_or_compute(stand_in_queries, "table", table=tmp_path / "other.pt")
    assert main(["config", "policy.query_extractor=table"]) == 2  # no policy.query_table: one line, exit 2


@pytest.mark.parametrize("name", list(MODEL_VECTORS))
def test_every_model_composes_and_runs_on_a_batch_from_the_env(name, batch, stand_in_queries):
    from objdis.cli.settings import model_spec

    spec = model_spec(load_config([f"model={name}", "profile=tiny"]))
    assert spec.name == name and spec.image_size == 64
    obs, _, _ = batch
    table = load_or_compute(stand_in_queries, "random")["features"]
    model = ActorCritic(spec, table)
    starts = torch.tensor([[True], [False], [False]])
    logits, values, state = model(obs, model.initial_state(1), starts)
    assert logits.shape == (3, 1, 11) and values.shape == (3, 1) and state.shape == (1, 1, spec.hidden)
    assert torch.isfinite(logits).all() and torch.isfinite(values).all()
    assert (spec.channels == 4) == (name == "nomask")
    # the vector input is wired: changing it changes the output (and only models with one read it)
    other = dict(obs, location=obs["location"] + 1.0, pose=obs["pose"] + 1.0, gps=obs["gps"] + 1.0)
    changed = not torch.allclose(model(other, model.initial_state(1), starts)[0], logits)
    assert changed == (MODEL_VECTORS[name] is not None)


def test_signed_locator_gives_a_four_long_location_input():
    from objdis.cli.settings import model_spec

    spec = model_spec(load_config(["model=mvole", "perception.locator.signed=true"]))
    assert spec.vector_length() == 4
    assert model_spec(load_config(["model=locmdm"])).vector_length() == 6


@pytest.mark.parametrize("kind", ["gru", "lstm"])
def test_the_core_over_a_rollout_equals_step_by_step_with_resets(kind):
    torch.manual_seed(0)
    core = RecurrentCore(kind, 5, 8)
    T, N = 7, 3
    x = torch.randn(T, N, 5)
    starts = torch.zeros(T, N, dtype=torch.bool)
    starts[0] = True
    starts[3, 1] = starts[5, 0] = starts[5, 2] = True
    state0 = torch.randn(core.state_layers, N, 8)
    y, last = core(x, state0, starts)
    s, ys = state0, []
    for t in range(T):
        yt, s = core(x[t : t + 1], s, starts[t : t + 1])
        ys.append(yt)
    torch.testing.assert_close(y, torch.cat(ys))
    torch.testing.assert_close(last, s)
    # a reset really forgets: env 1's output after its reset ignores what came before
    x2 = x.clone()
    x2[:3, 1] += 5.0
    y2, _ = core(x2, state0, starts)
    torch.testing.assert_close(y2[3:, 1], y[3:, 1])
    assert not torch.allclose(y2[:3, 1], y[:3, 1])


def test_model_spec_rejects_bad_values():
    from objdis.errors import FieldError

    for kwargs, field in (({"name": "bogus"}, "name"), ({"image_size": 20}, "image_size"),
                          ({"core": "transformer"}, "core"), ({"vector": "gpsx"}, "vector"),
                          ({"mask_scale": 0}, "mask_scale"), ({"mask_scale": 1.5}, "mask_scale")):
        with pytest.raises(FieldError) as e:
            ModelSpec(**kwargs)
        assert e.value.field == field


def test_eval_keeps_the_policys_perception_but_takes_the_commands_noise(stand_in_queries):
    from dataclasses import asdict

    from objdis.cli.settings import trained_policy_stack
    from objdis.perception.locator import LocatorConfig
    from objdis.perception.settings import PerceptionSettings

    trained = PerceptionSettings(locator=LocatorConfig(weighting="recency"))
    header = {"perception": asdict(trained), "render": [96, 96], "image_size": 64,
              "spec": {"name": "mdm", "vector_size": 3}}
    overrides = ["profile=tiny", "depth_noise=redwood", f"paths.queries={stand_in_queries}"]
    cfg = load_config(overrides)
    stack = trained_policy_stack(cfg, overrides, header, EnvConfig(kitchen_size="tiny", width=64, height=64))
    assert stack.perception.depth_noise.enabled  # the command's evaluation-time noise
    assert stack.perception.locator.weighting == "recency"  # the policy's own estimator settings
    assert (stack.env.width, stack.env.height, stack.image_size) == (96, 96, 64)  # its render and input size
    plain = trained_policy_stack(load_config(overrides[::2]), overrides[::2], header, EnvConfig(kitchen_size="tiny"))
    assert not plain.perception.depth_noise.enabled


def test_eval_keeps_the_segmenter_thresholds_the_policy_was_trained_at(stand_in_queries):
    from dataclasses import asdict

    from objdis.cli.settings import trained_policy_stack
    from objdis.perception.settings import PerceptionSettings

    seg = "docs/results/cpu/segmenter-lite0.pt"
    header = {"perception": asdict(PerceptionSettings(masks="predicted")), "render": [64, 64], "image_size": 64,
              "spec": {"name": "mdm", "vector_size": 3},
              "masks_segmenter": {"file": seg, "sha256": "-", "role_thresholds": [["source", 0.9, 0.95]]}}
    base = ["profile=tiny", f"paths.queries={stand_in_queries}", f"segmenter.checkpoint={seg}"]
    ec = EnvConfig(kitchen_size="tiny", width=64, height=64)
    stack = trained_policy_stack(load_config(base), base, header, ec)
    assert stack.segmenter.role_thresholds == (("source", 0.9, 0.95),)  # the training's, not the file's
    given = [*base, "segmenter.source_thresholds=[0.5,0.9]"]
    assert trained_policy_stack(load_config(given), given, header, ec).segmenter.role_thresholds == \
        (("source", 0.5, 0.9),)  # the command's own
    older = {k: v for k, v in header["masks_segmenter"].items() if k != "role_thresholds"}
    assert trained_policy_stack(load_config(base), base, dict(header, masks_segmenter=older),
                                ec).segmenter.role_thresholds == ()  # trained at the file's: the file's


def test_the_query_features_come_from_policy_query_segmenter_when_set(stand_in_queries, tmp_path):
    from objdis.cli.settings import query_features
    from objdis.config import load_config
    from objdis.perception import seg_model
    from objdis.perception.segmenter import ConditionalSegmenter
    from objdis.policy.query_features import extractor_tag

    torch.manual_seed(0)
    seg = tmp_path / "features-segmenter.pt"
    seg_model.save(seg, ConditionalSegmenter(query_fusion="global"), query_size=64, trained={}, half=True)
    base = ["profile=tiny", f"paths.queries={stand_in_queries}", "policy.query_extractor=segmenter"]
    masks_only = str(tmp_path / "masks-segmenter.pt")  # (not even a file: the features never read it)
    got = query_features(load_config([*base, f"segmenter.checkpoint={masks_only}", f"policy.query_segmenter={seg}"]))
    assert got["tag"] == extractor_tag("segmenter", str(seg))
    same = query_features(load_config([*base, f"segmenter.checkpoint={seg}"]))  # unset: segmenter.checkpoint's
    assert same["tag"] == got["tag"] and torch.equal(same["features"], got["features"])


def test_a_larger_mask_folds_into_channels_whose_union_is_the_image_size_mask(tiny_tasks, stand_in_queries):
    """model.mask_scale=2 at a 48 px image: the mask comes at 96 (the render's), and the network sees it as 4
    channels at 48 whose union is the plain 48 px mask: detail within a block, lost at scale 1, reaches the CNN."""
    from objdis.cli.settings import trained_policy_stack
    from objdis.errors import UserError
    from objdis.perception.settings import PerceptionSettings

    spec = ModelSpec(name="mdm", image_size=48, mask_scale=2, core="none", hidden=32, embed=32)
    assert (spec.mask_size, spec.channels) == (96, 8) and "mask at 96px" in spec.describe()
    ec = EnvConfig(kitchen_size="tiny", width=96, height=96, dataset_dir=str(tiny_tasks), query_size=64)
    env = EnvStack(ec, str(stand_in_queries), image_size=48, mask_size=spec.mask_size).build(0)
    try:
        obs, info = env.reset(seed=3)
        seen = []
        for _ in range(150):  # the expert walks up to the source: its gated mask appears
            raw = env.last_raw["source_mask"]
            assert obs["mask"].shape == (1, 96, 96) and obs["rgb"].shape == (3, 48, 48)
            folded = torch.nn.functional.pixel_unshuffle(torch.from_numpy(obs["mask"][None]).float(), 2)[0]
            np.testing.assert_array_equal(folded.amax(0).numpy().astype(np.uint8), max_pool_mask(raw, 48))
            seen.append(int(raw.sum()))
            if sum(n > 0 for n in seen) >= 5:
                break
            obs, _, term, trunc, info = env.step(info["expert_action"])
            assert not (term or trunc)
    finally:
        env.close()
    assert max(seen) > 0  # the source was in view: the comparison saw a mask

    torch.manual_seed(0)
    model = ActorCritic(spec, torch.randn(4, 16))
    blank = {"rgb": torch.zeros(1, 1, 3, 48, 48, dtype=torch.uint8), "depth": torch.ones(1, 1, 1, 48, 48),
             "query": torch.zeros(1, 1, 1, dtype=torch.long), "pickup": torch.zeros(1, 1, 1)}
    left, right = torch.zeros(1, 1, 1, 96, 96, dtype=torch.uint8), torch.zeros(1, 1, 1, 96, 96, dtype=torch.uint8)
    left[..., 40:50, 40], right[..., 40:50, 41] = 1, 1  # the same column of 48 px blocks, the other half of it
    starts = torch.ones(1, 1, dtype=torch.bool)
    a = model(dict(blank, mask=left), model.initial_state(1), starts)[0]
    b = model(dict(blank, mask=right), model.initial_state(1), starts)[0]
    assert not torch.allclose(a, b)

    header = {"perception": asdict(PerceptionSettings()), "render": [96, 96], "image_size": 48,
              "spec": {"name": "mdm", "vector_size": 3, "mask_scale": 2}}
    overrides = ["profile=tiny", f"paths.queries={stand_in_queries}"]
    stack = trained_policy_stack(load_config(overrides), overrides, header, ec)
    assert (stack.image_size, stack.mask_size) == (48, 96)  # evaluated with the mask it trained on
    with pytest.raises(UserError, match="larger than the render"):
        trained_policy_stack(load_config(overrides), overrides, dict(header, render=[64, 64]), ec)


def test_a_policy_saved_before_mask_scale_resumes_and_starts_a_run():
    """The shipped policies' specs lack mask_scale: init_from and resume compare them with today's defaults."""
    from objdis.policy import checkpoint

    old = checkpoint.read("docs/results/cpu/mdm-gt.pt")["spec"]
    assert "mask_scale" not in old  # a file from before the field (if this fails, pick another old file)
    assert ModelSpec.saved(old) == asdict(ModelSpec(**{**old, "mask_scale": 1}))
