import numpy as np
import pytest
from scipy.spatial.transform import Rotation


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def random_rotation(seed):
    return Rotation.random(random_state=seed).as_matrix()
