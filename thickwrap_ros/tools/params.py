"""
``python -m thickwrap_ros params``: the README's parameter tables, generated from the schema.

A test keeps the README's tables (between its ``parameters:begin`` and ``parameters:end``
marks) equal to this output.
"""

from __future__ import annotations

from ..model.presets import DEFAULT_CONFIG, default_config_path, load_parameters
from ..model.schema import KEYS, NODE_PARAMS, SOURCE_NAME, SOURCE_PARAMS


def parameter_table_markdown() -> str:
    """Return the README's parameter tables, generated from the specs above."""
    defaults = load_parameters(default_config_path())
    source = load_parameters(default_config_path('abduction_source.yaml'), SOURCE_NAME)
    surface, muscle = defaults['surfaces'][0], defaults['muscles'][0]

    def rows(specs: dict, values: dict, prefix: str = '') -> list[str]:
        out = []
        for key, s in specs.items():
            v = values.get(key, s.default)
            shown = ', '.join(map(str, v)) if isinstance(v, (list, tuple)) else v
            shown = '–' if shown is None else f'`{shown}`'
            when = 'yes' if s.runtime else 'no (read-only)'
            out.append(
                f'| `{prefix}{key}` | {s.kind} | {shown} | {s.allowed()} | {when} | '
                f'{s.description} |'
            )
        return out

    head = [
        '| parameter | type | default | allowed | runtime | description |',
        '| --- | --- | --- | --- | --- | --- |',
    ]
    return '\n'.join(
        [
            '### thickwrap_node',
            '',
            *head,
            *rows(NODE_PARAMS, {k: s.default for k, s in NODE_PARAMS.items()}),
            '',
            'The model (`thickwrap_ros/model/schema.py`; defaults from '
            f'`config/{DEFAULT_CONFIG}`; a muscle has the fields of its profile only, a surface '
            'those of its shape):',
            '',
            *head,
            *rows(KEYS['joint'], defaults['joint'], 'joint.'),
            *rows({'surfaces': KEYS['file']['surfaces']}, defaults),
            *rows(KEYS['<surface>'], defaults[surface], '<surface>.'),
            *rows({'muscles': KEYS['file']['muscles']}, defaults),
            *rows(KEYS['<muscle>'], defaults[muscle], '<muscle>.'),
            '',
            '### abduction_source (`config/abduction_source.yaml`)',
            '',
            *head,
            *rows(SOURCE_PARAMS, source),
        ]
    )


def add_parser(sub) -> None:
    """Register ``params`` on the command line's subparsers."""
    pp = sub.add_parser('params', help='the parameter tables of the node and the source')
    pp.set_defaults(func=lambda args: print(parameter_table_markdown()) or 0)
