"""Layer 1: the imitation trainers' pure parts -- the teacher-forcing schedule and the masked loss."""

from __future__ import annotations

import math

import pytest
import torch

from objdis.errors import FieldError
from objdis.train.imitation import NO_LABEL, ImitationConfig, imitation_loss, teacher_forcing_beta


def test_the_beta_schedule_has_its_three_stages():
    cfg = ImitationConfig(forcing_frames=100, anneal_frames=200, beta_start=0.8)
    assert teacher_forcing_beta("dagger", 0, cfg) == 0.8 and teacher_forcing_beta("dagger", 99, cfg) == 0.8
    assert teacher_forcing_beta("dagger", 200, cfg) == pytest.approx(0.4)  # half way down
    assert teacher_forcing_beta("dagger", 300, cfg) == 0.0 and teacher_forcing_beta("dagger", 10**6, cfg) == 0.0
    assert teacher_forcing_beta("bc", 10**6, cfg) == 1.0 and teacher_forcing_beta("ppo", 0, cfg) == 0.0
    assert teacher_forcing_beta("dagger", 100, ImitationConfig(forcing_frames=100, anneal_frames=0)) == 0.0


def test_the_loss_is_the_cross_entropy_of_labelled_states_only():
    logits = torch.tensor([[[2.0, 0.0, 0.0], [0.0, 3.0, 0.0]], [[0.0, 0.0, 1.0], [5.0, 0.0, 0.0]]])
    labels = torch.tensor([[0, 1], [NO_LABEL, 2]])
    out = imitation_loss(logits, labels)
    expected = [-torch.log_softmax(logits[0, 0], 0)[0], -torch.log_softmax(logits[0, 1], 0)[1],
                -torch.log_softmax(logits[1, 1], 0)[2]]
    assert float(out["loss"]) == pytest.approx(float(sum(expected) / 3))
    assert float(out["accuracy"]) == pytest.approx(2 / 3) and float(out["labelled"]) == pytest.approx(0.75)
    # a masked state gets no gradient
    logits = logits.clone().requires_grad_(True)
    imitation_loss(logits, labels)["loss"].backward()
    assert torch.all(logits.grad[1, 0] == 0) and torch.any(logits.grad[0, 0] != 0)
    none = imitation_loss(logits, torch.full((2, 2), NO_LABEL))
    assert float(none["loss"].detach()) == 0.0 and not math.isnan(float(none["loss"].detach()))


@pytest.mark.parametrize("kwargs,field", [({"beta_start": 1.5}, "beta_start"), ({"replay": 0}, "replay"),
                                          ({"lr": 0.0}, "lr"), ({"forcing_frames": -1}, "forcing_frames"),
                                          ({"replay_sample": 0}, "replay_sample")])
def test_settings_out_of_range_name_their_field(kwargs, field):
    with pytest.raises(FieldError) as e:
        ImitationConfig(**kwargs)
    assert e.value.field == field


def test_phase_accuracy_splits_the_search_from_the_located_states():
    from objdis.train.imitation import phase_accuracy, target_known

    signed = torch.tensor([[0.1, 0.2, 0.3, 1.0], [0.0, 0.0, 0.0, 0.0]])
    assert target_known(signed).tolist() == [True, False]
    unsigned = torch.tensor([[4.0, 4.0, 4.0], [0.5, 4.0, 4.0]])  # the original's unseen value, then a located one
    assert target_known(unsigned).tolist() == [False, True]
    logits = torch.tensor([[5.0, 0.0], [5.0, 0.0], [0.0, 5.0], [0.0, 5.0]])
    labels = torch.tensor([0, 1, 1, NO_LABEL])
    known = torch.tensor([True, False, False, True])
    out = phase_accuracy(logits, labels, known)
    assert out["accuracy_located"] == 1.0 and out["accuracy_search"] == 0.5  # (the unlabelled state left out)
    assert out["share_search"] == 0.5 and out["share_located"] == 0.25
    assert math.isnan(phase_accuracy(logits, labels, torch.zeros(4, dtype=torch.bool))["accuracy_located"])
