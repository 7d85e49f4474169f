"""Bash completion for `hcs`: verbs and subverbs from the argparse tree, topic, node
and executable names asked from `hcs` itself when a word needs them (ROS-free here)."""
from __future__ import annotations

import argparse

# (verb, subverb) -> what its first positional names
_DYNAMIC = {('topic', 'echo'): 'topics', ('topic', 'hz'): 'topics', ('topic', 'info'): 'topics',
            ('topic', 'pub'): 'topics', ('node', 'info'): 'nodes', ('param', 'list'): 'nodes',
            ('param', 'get'): 'nodes', ('param', 'set'): 'nodes', ('param', 'dump'): 'nodes',
            ('param', 'load'): 'nodes'}


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:   # argparse keeps sub-commands only here
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def tree(parser: argparse.ArgumentParser) -> dict[str, list[str]]:
    return {verb: sorted(_subparsers(p)) for verb, p in _subparsers(parser).items()}


def words(parser: argparse.ArgumentParser, request: list[str]) -> list[str]:
    """Candidates for `hcs completion bash WORDS...`: 'packages', 'executables PKG'."""
    from hcs_cli.executables import packages
    if request[0] == 'packages':
        return list(packages())
    if request[0] == 'executables' and len(request) > 1:
        return packages().get(request[1], [])
    return []


def bash_script(parser: argparse.ArgumentParser) -> str:
    t = tree(parser)
    cases = '\n'.join(f'      {verb}) subs="{" ".join(subs)}";;' for verb, subs in t.items() if subs)
    # names with and without the leading slash (hcs takes both)
    dyn = '\n'.join(f'      "{v} {s}") COMPREPLY=($(compgen -W "$(hcs {kind[:-1]} list 2>/dev/null '
                    f'| sed \'p; s#^/##\')" -- "$cur"));;' for (v, s), kind in _DYNAMIC.items())
    mode_choices = ''
    for action in _subparsers(parser)['mode']._actions:
        if action.dest == 'mode_verb':
            mode_choices = ' '.join(action.choices)
    return f'''# bash completion for hcs: eval "$(hcs completion bash)"
_hcs() {{
  local cur=${{COMP_WORDS[COMP_CWORD]}} subs=""
  if [ "$COMP_CWORD" -eq 1 ]; then
    COMPREPLY=($(compgen -W "{' '.join(t)}" -- "$cur")); return
  fi
  if [ "$COMP_CWORD" -eq 2 ]; then
    case ${{COMP_WORDS[1]}} in
{cases}
      mode) subs="{mode_choices}";;
      run) subs="$(hcs completion bash packages 2>/dev/null)";;
      completion) subs="bash";;
    esac
    COMPREPLY=($(compgen -W "$subs" -- "$cur")); return
  fi
  if [ "$COMP_CWORD" -eq 3 ]; then
    case "${{COMP_WORDS[1]}} ${{COMP_WORDS[2]}}" in
{dyn}
      "bag "*) COMPREPLY=($(compgen -f -- "$cur"));;
      "run "*) COMPREPLY=($(compgen -W "$(hcs completion bash executables ${{COMP_WORDS[2]}} 2>/dev/null)" -- "$cur"));;
    esac
    return
  fi
  COMPREPLY=($(compgen -f -- "$cur"))
}}
complete -F _hcs hcs'''
