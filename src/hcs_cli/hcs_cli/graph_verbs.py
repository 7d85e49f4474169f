"""hcs node list | info, hcs service list | call, hcs mode (rclpy shell)."""
from __future__ import annotations

from hcs_cli import msg_yaml
from hcs_cli.errors import Failed, Usage
from hcs_cli.mode_verbs import MODE_VERBS
from hcs_cli.shell import Session, absolute, service_class

SET_MODE = '/hcs/controller/set_mode'
TIMEOUT_S = 10.0


def node_list(args) -> int:
    with Session(args.spin_time) as s:
        s.discovered()
        names = [s.full_name(n, ns) for n, ns in s.nodes()]
    for name in sorted(names):
        print(name)
    return 0


def node_info(args) -> int:
    with Session(args.spin_time) as s:
        name, ns = s.resolve_node(args.node)
        s.discovered()
        n = s.node
        sections = (('Subscribers', n.get_subscriber_names_and_types_by_node(name, ns)),
                    ('Publishers', n.get_publisher_names_and_types_by_node(name, ns)),
                    ('Service Servers', n.get_service_names_and_types_by_node(name, ns)),
                    ('Service Clients', n.get_client_names_and_types_by_node(name, ns)))
    print(s.full_name(name, ns))
    for title, items in sections:
        print(f'  {title}:')
        for topic, types in sorted(items):
            print(f"    {topic}: {', '.join(types)}")
    print('  Action Servers:\n  Action Clients:')
    return 0


def service_list(args) -> int:
    with Session(args.spin_time) as s:
        s.discovered()
        services = s.services()
    for name in sorted(services):
        print(f"{name} [{', '.join(services[name])}]" if args.show_types else name)
    return 0


def service_call(args) -> int:
    name = absolute(args.service)
    values = msg_yaml.parse_argument(args.values, 'request')
    srv = service_class(args.service_type)
    try:
        request = msg_yaml.set_fields(srv.Request(), values)
    except ValueError as exc:
        raise Usage(f'{args.service_type} request: {exc}') from None
    with Session(args.spin_time) as s:
        s.service_types(name)
        client = s.node.create_client(srv, name)
        s.wait_for_service(client, TIMEOUT_S)
        print('requester: making request:', request, flush=True)
        response = s.call(client, request, args.timeout)
    print('\nresponse:')
    print(response)
    return 0


def mode(args) -> int:
    from hcs_msgs.srv import SetMode
    wanted = MODE_VERBS[args.mode_verb]
    with Session(args.spin_time) as s:
        client = s.node.create_client(SetMode, SET_MODE)
        s.wait_for_service(client, max(args.spin_time, TIMEOUT_S), code_if_missing=1)
        resp = s.call(client, SetMode.Request(mode=wanted), args.timeout)
    line = f'{wanted}: {"done" if resp.success else "refused"}: {resp.message} (mode {resp.mode})'
    if not resp.success:
        raise Failed(line)
    print(line)
    return 0
