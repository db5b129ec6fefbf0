"""The oneDNN convolution paths of nkf.backbone.Conv3d against PyTorch's stock Conv3d."""

import pytest
import torch

from nkf.backbone import Conv3d

pytestmark = pytest.mark.skipif(not torch.backends.mkldnn.is_available(), reason="PyTorch built without oneDNN")


def pair(cin, cout, kernel=3, padding=1, seed=0):
    torch.manual_seed(seed)
    ours = Conv3d(cin, cout, kernel, padding=padding)
    stock = torch.nn.Conv3d(cin, cout, kernel, padding=padding)
    stock.load_state_dict(ours.state_dict())
    return ours, stock


def grid(c, d, h, w, seed=1):
    g = torch.Generator().manual_seed(seed)
    return torch.randn(1, c, d, h, w, generator=g).contiguous(memory_format=torch.channels_last_3d)


@pytest.mark.parametrize("shape", [(6, 8, 8, 8), (6, 7, 8, 6)])  # odd depth: no slabs
def test_forward_without_gradients_matches_stock(shape):
    ours, stock = pair(shape[0], 5)
    x = grid(*shape)
    with torch.no_grad():
        assert torch.allclose(ours(x), stock(x.contiguous()), atol=1e-5)


@pytest.mark.parametrize("shape,kernel,padding", [((6, 8, 8, 8), 3, 1), ((4, 6, 5, 7), 3, 1), ((6, 8, 8, 8), 1, 0),
                                                  ((6, 7, 8, 6), 3, 1)])
def test_values_and_gradients_match_stock(shape, kernel, padding):
    ours, stock = pair(shape[0], 5, kernel, padding)
    x = grid(*shape)
    if shape[1] % 2 == 0:  # a small single grid: PyTorch would take slow_conv3d, so the slab form runs
        assert ours._slabs_apply(x, ours.weight, ours.bias)
    xa, xb = x.clone().requires_grad_(True), x.contiguous().requires_grad_(True)
    ya, yb = ours(xa), stock(xb)
    assert ya.shape == yb.shape
    assert torch.allclose(ya, yb, atol=1e-5)
    g = torch.randn(yb.shape, generator=torch.Generator().manual_seed(2))
    (ya * g).sum().backward()
    (yb * g).sum().backward()
    assert torch.allclose(xa.grad, xb.grad, atol=1e-4)
    assert torch.allclose(ours.weight.grad, stock.weight.grad, atol=1e-4)
    assert torch.allclose(ours.bias.grad, stock.bias.grad, atol=1e-4)
