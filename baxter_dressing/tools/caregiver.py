# SPDX-License-Identifier: Apache-2.0
"""
dressing_kb: a caregiver's view of the constraint knowledge base.

Works on the database file, also while constraint_kb runs (SQLite WAL; every change is one
transaction, and the node publishes what it reads on its next update or user switch).
"""

import argparse
import json
import os
import sys

from baxter_dressing.core.constraints import Constraint
from baxter_dressing.storage.constraint_store import (
    ConstraintStore, default_database_path, StoreError)
from baxter_dressing.storage.private_files import PRIVATE_UMASK, write_private_path

WHO = 'dressing_kb (command line)'  # who made a change, in the user's history


def _parse_target(text):
    """Split ``head.x`` into ('head', 'x')."""
    part, _, dimension = text.partition('.')
    if not part or not dimension:
        raise argparse.ArgumentTypeError(f'expected BODY_PART.DIMENSION, e.g. head.x, '
                                         f'got {text!r}')
    return part, dimension


def build_parser():
    """Return the argument parser."""
    parser = argparse.ArgumentParser(prog='dressing_kb',
                                     description=__doc__.strip().splitlines()[0])
    parser.add_argument('--database', default=str(default_database_path()),
                        help='the SQLite file (default: %(default)s)')
    commands = parser.add_subparsers(dest='command', required=True)
    commands.add_parser('users', help='list users')
    show = commands.add_parser('show', help="show a user's constraints")
    show.add_argument('user')
    history = commands.add_parser('history', help="show a user's episodes")
    history.add_argument('user')
    edit = commands.add_parser('set', help='add or change a constraint')
    edit.add_argument('user')
    edit.add_argument('target', type=_parse_target, help='BODY_PART.DIMENSION, e.g. head.x')
    edit.add_argument('relation', choices=('>', '<'))
    edit.add_argument('value', type=float)
    edit.add_argument('--confidence', type=float, default=1.0,
                      help='initial confidence (default 1.0)')
    delete = commands.add_parser('delete', help='delete a constraint')
    delete.add_argument('user')
    delete.add_argument('target', type=_parse_target)
    delete.add_argument('relation', choices=('>', '<'))
    reset = commands.add_parser('reset', help="delete all of a user's constraints")
    reset.add_argument('user')
    export = commands.add_parser('export', help='write a user as JSON (- for stdout)')
    export.add_argument('user')
    export.add_argument('file')
    load = commands.add_parser('import', help="replace a user's constraints from JSON")
    load.add_argument('file')
    load.add_argument('--user', help='import under this user id instead')
    return parser


def _show(store, user, out):
    constraints = store.constraints(user)
    if not constraints:
        print(f'{user}: no constraints', file=out)
    for constraint in constraints:
        print(f'{constraint.describe():28s} conf {constraint.confidence:.2f} '
              f'(N_s {constraint.n_satisfied}, N_f {constraint.n_failed})', file=out)


def run_command(args, out=sys.stdout):
    """Carry out parsed ``args``; return the exit code."""
    read_only = args.command in ('users', 'show', 'history', 'export')
    try:
        with ConstraintStore(args.database, read_only=read_only) as store:
            if args.command == 'users':
                for user in store.users():
                    print(user, file=out)
            elif args.command == 'show':
                _show(store, args.user, out)
            elif args.command == 'history':
                for episode in store.episodes(args.user):
                    print(f'{episode["episode_id"]}: {episode["template"]}, '
                          f'{episode["outcome"]}, {episode["duration"]:.1f} s, '
                          f'{episode["interactions"]} requests', file=out)
            elif args.command == 'set':
                part, dimension = args.target
                store.set_constraint(args.user, Constraint(
                    part, dimension, args.relation, args.value,
                    initial_confidence=args.confidence), who=WHO)
                _show(store, args.user, out)
            elif args.command == 'delete':
                part, dimension = args.target
                if not store.delete_constraint(args.user, (part, dimension, args.relation),
                                               who=WHO):
                    print(f'{args.user} has no constraint {part}.{dimension} {args.relation}',
                          file=sys.stderr)
                    return 1
            elif args.command == 'reset':
                print(f'deleted {store.reset(args.user, who=WHO)} constraints', file=out)
            elif args.command == 'export':
                text = json.dumps(store.export_user(args.user), indent=2)
                if args.file == '-':
                    print(text, file=out)
                else:
                    # Health data: a new 0600 file, never an existing file or a link.
                    write_private_path(args.file, text + '\n', replace=False)
            elif args.command == 'import':
                with open(args.file, encoding='utf-8') as stream:
                    data = json.load(stream)
                user = store.import_user(data, args.user)
                _show(store, user, out)
    except (StoreError, ValueError, OSError) as error:
        print(f'dressing_kb: {error}', file=sys.stderr)
        return 2
    return 0


def main(argv=None):
    """Entry point of ``dressing_kb``."""
    os.umask(PRIVATE_UMASK)
    return run_command(build_parser().parse_args(argv))


if __name__ == '__main__':
    sys.exit(main())
