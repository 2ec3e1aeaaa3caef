"""hsv_gym: aerothermoelastic control-surface / fuselage simulator and Gymnasium envs."""
from hsv_gym import envs as _envs  # noqa: E402,F401  registers the Gymnasium ids (light: no ROM/simulator import)
from hsv_gym._version import __version__  # noqa: E402,F401
