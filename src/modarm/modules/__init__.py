"""General modules: bodies joined by joints, with connectors (the CoBRA/timor module model).

* :mod:`~modarm.modules.model`: :class:`Module`, :class:`Body`, :class:`Joint`,
  :class:`Connector`, :class:`Geometry`, :class:`ModuleDB` (frozen values).
* :mod:`~modarm.modules.cobra_db`: read and write CoBRA/timor ``modules.json``.
* :mod:`~modarm.modules.chain`: serial chains (base, modules, end effector), their validation,
  text form, direct kinematics, and the size of the space of chains.
* :mod:`~modarm.modules.compile`: a chain compiled to a :class:`ChainModel` (D-H chain, bodies
  and skeleton anchored to D-H frames).
* :mod:`~modarm.modules.paper`: the paper's catalog as a module DB.
"""

from modarm.modules._errors import ChainError, ModuleDBError
from modarm.modules.chain import (
    Chain,
    ChainElement,
    ChainSpace,
    assembly_from_json,
    assembly_problem,
    assembly_to_json,
    chain_fk,
    chain_from_json,
    count_chains,
    format_chain,
    make_chain,
    parse_chain,
    random_chain,
    validate_chain,
)
from modarm.modules.cobra_db import db_from_json, db_to_json, read_db, sample_db_path, write_db
from modarm.modules.compile import ChainModel, compile_chain
from modarm.modules.model import (
    Body,
    Connector,
    Geometry,
    Joint,
    Module,
    ModuleDB,
    ModuleHeader,
)
from modarm.modules.paper import paper_chain, paper_db

__all__ = [
    "Body",
    "Chain",
    "ChainElement",
    "ChainError",
    "ChainModel",
    "ChainSpace",
    "Connector",
    "Geometry",
    "Joint",
    "Module",
    "ModuleDB",
    "ModuleDBError",
    "ModuleHeader",
    "assembly_from_json",
    "assembly_problem",
    "assembly_to_json",
    "chain_fk",
    "chain_from_json",
    "compile_chain",
    "count_chains",
    "db_from_json",
    "db_to_json",
    "format_chain",
    "make_chain",
    "paper_chain",
    "paper_db",
    "parse_chain",
    "random_chain",
    "read_db",
    "sample_db_path",
    "validate_chain",
    "write_db",
]
