"""Regenerate models/uvms.urdf from models/uvms.toml (run after editing the TOML).

    python models/generate_uvms_urdf.py

The DH-to-URDF conversion is documented in uvms_wbc/model/urdf_builder.py; a test checks that the
committed URDF is what this script writes.
"""

from pathlib import Path

from uvms_wbc.model import load_parameters, urdf_from_parameters

here = Path(__file__).resolve().parent
(here / "uvms.urdf").write_text(urdf_from_parameters(load_parameters(here / "uvms.toml")))
print(f"wrote {here / 'uvms.urdf'}")
