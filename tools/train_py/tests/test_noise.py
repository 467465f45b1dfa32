import numpy as np
import pytest

from nca_lab.noise import pcg_hash, seeded_state_numpy, seeded_states


def _pcg_python(v: int) -> int:
    """An independent implementation with Python integers and explicit masks."""
    m = 0xFFFFFFFF
    state = (v * 747796405 + 2891336453) & m
    word = (((state >> ((state >> 28) + 4)) ^ state) * 277803737) & m
    return (word >> 22) ^ word


@pytest.mark.parametrize("v", [0, 1, 7, 12345, 2**31, 2**32 - 1])
def test_pcg_matches_independent_implementation(v):
    assert int(pcg_hash(np.uint32(v))) == _pcg_python(v)


def test_seeded_state_bits_follow_the_spec():
    s = seeded_state_numpy(9, 3, 4, 5, 0.5)
    seed_hash = _pcg_python(9)
    for c, y, x in [(0, 0, 0), (2, 3, 4), (1, 2, 0)]:
        bits = _pcg_python(((y * 5 + x) * 3 + c + seed_hash) & 0xFFFFFFFF)
        u = np.float32(bits >> 8) * np.float32(2.0**-24)
        assert s[c, y, x] == (u - np.float32(0.5)) * np.float32(0.5)


def test_seeded_states_range_seeds_and_batch():
    a = seeded_states(5, 3, 12, 32, 32, 1.0)
    assert a.shape == (3, 12, 32, 32) and a.dtype.is_floating_point
    assert a.min() >= -0.5 and a.max() < 0.5
    assert abs(a.mean().item()) < 0.01 and abs(a.std().item() - (1 / 12) ** 0.5) < 0.01
    assert not np.array_equal(a[0].numpy(), a[1].numpy())
    assert np.array_equal(a[1].numpy(), seeded_states(6, 1, 12, 32, 32, 1.0)[0].numpy())


def test_bad_seed_is_refused():
    with pytest.raises(ValueError, match="seed"):
        seeded_state_numpy(-1, 3, 4, 4, 1.0)
