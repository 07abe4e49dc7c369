"""shellbody: Reissner-Mindlin shell elements as flexible bodies for multibody co-simulation."""
from pathlib import Path as _Path

# fmu/ and models/ sit beside shellbody/ in the repository and are installed as
# shellbody.fmu and shellbody.models; a source checkout imports them the same way.
_checkout = _Path(__file__).resolve().parent.parent
if (_checkout / "fmu" / "__init__.py").is_file() and (_checkout / "models" / "__init__.py").is_file():
    __path__.append(str(_checkout))
