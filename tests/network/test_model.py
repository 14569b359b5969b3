"""Shapes, the 0.9 bound, per-frame caching equal to the batched forward, config validation."""

import pytest
import torch

from bicast_sim.network.config import ConfigError, NetworkConfig, TrainConfig
from bicast_sim.network.model import AuthorityNet, clean_safety, resize_frames, sinusoidal_embedding

TINY = NetworkConfig.small(
    image_size=32,
    cnn_width=8,
    visual_dim=32,
    fsr_dim=8,
    safety_dim=8,
    layers=1,
    heads=4,
    ff_dim=32,
    head_hidden=16,
)


def _inputs(b=3, f=4, size=40):
    torch.manual_seed(0)
    return torch.rand(b, f, 3, size, size), torch.randn(b, f, 6), torch.rand(b, f, 2) * 3


@torch.no_grad()
def test_shapes_and_bounds():
    model = AuthorityNet(TINY).eval()
    out = model(*_inputs())
    assert out.shape == (3, 2, TINY.chunk)
    assert float(out.min()) >= 0.0 and float(out.max()) <= 0.9
    # saturate both heads: the output reaches but never exceeds 0.9
    with torch.no_grad():
        for head in (model.head_left, model.head_right):
            head[-1].bias.fill_(1e4)
    out = model(*_inputs())
    assert torch.all(out <= 0.9) and torch.allclose(out, torch.full_like(out, 0.9))


@pytest.mark.parametrize(
    "change",
    [
        {"chunk": 1},
        {"chunk": 10},
        {"use_fsr": False, "use_safety": False, "heads": 4},
        {"use_safety": False, "heads": 2},
        {"fusion": "pool"},
        {"backbone": "cnn3"},
    ],
)
def test_variants(change):
    config = TINY.replace(**change)
    out = AuthorityNet(config).eval()(*_inputs())
    assert out.shape == (3, 2, config.chunk)


def test_cached_frame_features_give_the_batched_result():
    model = AuthorityNet(TINY).eval()
    frames, fsr, safety = _inputs(b=1)
    with torch.no_grad():
        whole = model(frames, fsr, safety)
        cached = torch.stack([model.encode_frames(frames[0, k : k + 1])[0] for k in range(4)])[None]
        parts = model.fuse(cached, fsr, safety)
    torch.testing.assert_close(whole, parts, rtol=1e-5, atol=1e-6)


def test_modalities_are_used_or_ignored():
    frames, fsr, safety = _inputs(b=1)
    vision_only = AuthorityNet(TINY.replace(use_fsr=False, use_safety=False)).eval()
    full = AuthorityNet(TINY).eval()
    with torch.no_grad():
        assert torch.equal(
            vision_only(frames, fsr, safety), vision_only(frames, fsr * 5, safety * 2)
        )
        assert not torch.allclose(full(frames, fsr, safety), full(frames, fsr * 5, safety * 2))


def test_helpers():
    pe = sinusoidal_embedding(4, 6)
    assert (
        pe[0, 0] == 0
        and pe[0, 1] == 1
        and pe[1, 0] == pytest.approx(torch.sin(torch.tensor(1.0)).item())
    )
    s = clean_safety(torch.tensor([[float("nan"), float("inf")], [0.5, -30.0]]))
    assert s.tolist() == [[1.0, 10.0], [0.5, -2.0]]
    x = torch.rand(2, 3, 3, 50, 50)
    assert resize_frames(x, 25).shape == (2, 3, 3, 25, 25) and resize_frames(x, 50) is x


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"backbone": "resnet99"}, "backbone"),
        ({"window": 0}, "window"),
        ({"heads": 7}, "heads"),
        ({"alpha_max": 1.5}, "alpha_max"),
        ({"fusion": "lstm"}, "fusion"),
        ({"backbone": "small", "pretrained_path": "x.pt"}, "pretrained_path"),
        ({"image_size": 16}, "image_size"),
    ],
)
def test_bad_network_config(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        NetworkConfig(**kwargs)


def test_bad_train_config_and_roundtrip():
    with pytest.raises(ConfigError, match="lr"):
        TrainConfig(lr=0)
    with pytest.raises(ConfigError, match="l1_reduction"):
        TrainConfig(l1_reduction="max")
    with pytest.raises(ConfigError, match="unknown"):
        NetworkConfig.from_dict({"backbone": "small", "colour": 3})
    assert NetworkConfig.from_dict(TINY.to_dict()) == TINY
    paper = NetworkConfig()
    assert (
        paper.backbone,
        paper.image_size,
        paper.window,
        paper.chunk,
        paper.visual_dim,
        paper.fsr_dim,
        paper.safety_dim,
        paper.layers,
    ) == ("resnet50", 224, 4, 5, 1024, 128, 64, 8)
    assert (
        TrainConfig().w_left,
        TrainConfig().lambda_s,
        TrainConfig().lambda_1,
        TrainConfig().epochs,
        TrainConfig().batch_size,
    ) == (0.6, 0.1, 1e-3, 60, 32)


def test_missing_pretrained_file_is_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="not found"):
        AuthorityNet(
            NetworkConfig.small(backbone="resnet18", pretrained_path=str(tmp_path / "none.pt"))
        )
