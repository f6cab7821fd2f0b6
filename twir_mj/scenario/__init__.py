"""A scenario: the validated schema (`schema`, its reference and disturbance specs in `signal_specs`,
its error lines in `messages`), its bounded YAML input (`yaml_input`), command-line overrides."""

from twir_mj._moved import package_face

__all__ = ['Scenario', 'load_scenario', 'parse_scenario', 'shortened', 'with_changes']
_FACE = {'Scenario': 'twir_mj.scenario.schema', 'load_scenario': 'twir_mj.scenario.schema', 'parse_scenario': 'twir_mj.scenario.schema', 'with_changes': 'twir_mj.scenario.schema', 'shortened': 'twir_mj.scenario.schema'}
__getattr__, __dir__ = package_face(__name__, _FACE, forward='twir_mj.scenario.schema')
