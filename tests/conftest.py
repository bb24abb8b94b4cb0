import logging

import pytest

from wingstore.config import ModelConfig
from wingstore.model import build_model, build_wing

logging.getLogger("skfem").setLevel(logging.WARNING)


@pytest.fixture(scope="session")
def wing():
    return build_wing()


@pytest.fixture(scope="session")
def model_029():
    return build_model(ModelConfig().with_store_span(0.29))


@pytest.fixture(scope="session")
def model_068():
    return build_model(ModelConfig().with_store_span(0.68))
