# --- hypothesis profiles (identification tests) -----------------------------
# "ci" (the default) is deterministic and bounded; HYPOTHESIS_PROFILE=dev explores more.
import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci",
    derandomize=True,
    max_examples=25,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", max_examples=300, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
# ---------------------------------------------------------------------------
