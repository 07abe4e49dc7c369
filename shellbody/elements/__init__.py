"""Shell elements behind one interface (:class:`ShellElement`)."""
from ..errors import SceneError
from .base import ShellElement
from .dsg3 import DSG3
from .ecss_mitc3 import ECSS_MITC3
from .mitc3 import MITC3
from .curved_mitc3_plus import MITC3_PLUS
from .mitc3_plus import ECSS_MITC3_PLUS, MITC3_PLUS_FLAT
from .nsfem import NS_FEM

ELEMENTS: dict[str, ShellElement] = {e.name: e for e in (MITC3, ECSS_MITC3, DSG3, NS_FEM, MITC3_PLUS, MITC3_PLUS_FLAT,
                                                      ECSS_MITC3_PLUS)}


def get_element(name: str) -> ShellElement:
    try:
        return ELEMENTS[name.lower()]
    except KeyError:
        raise SceneError(f"unknown element '{name}', expected one of {sorted(ELEMENTS)}") from None
