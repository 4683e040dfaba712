"""Registries of laws and plants: entry points of other packages, clashes, broken plugins."""
from __future__ import annotations

import re

import pytest

from hydro_sync_nodes.core.controllers import CONTROLLERS, register
from hydro_sync_nodes.core.controllers.registry import _check_controller
from hydro_sync_nodes.core.errors import ConfigError
from hydro_sync_nodes.core.plugins import FAILURE_HOOKS, Registry


LAW = '''
from hydro_sync_nodes.core.controllers.pid import PidController

class {cls}(PidController):
    name = {name!r}
'''


def _registry() -> Registry:
    reg = Registry('controller', lambda cls: cls.name, _check_controller)
    for name in CONTROLLERS.builtin():
        reg.register(CONTROLLERS[name])
    return reg


def test_a_plugin_law_is_found_through_its_entry_point(tmp_path, monkeypatch, plugin_site):
    plugin_site(tmp_path, 'my-laws', 'controllers', {'my_pid': 'my_laws:MyPid'}, {'my_laws': LAW.format(cls='MyPid', name='my_pid')})
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = _registry()
    assert reg.lookup('my_pid').__name__ == 'MyPid'
    assert reg.package('my_pid') == 'my-laws' and reg.package('pid') == 'hydro_sync_nodes'
    assert 'my_pid' not in reg.builtin() and reg.failures == {}


def test_a_name_taken_twice_names_both_packages_on_every_use(tmp_path, monkeypatch, plugin_site):
    plugin_site(tmp_path, 'shadow-laws', 'controllers', {'pid': 'shadow_laws:OtherPid'}, {'shadow_laws': LAW.format(cls='OtherPid', name='pid')})
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = _registry()
    message = re.escape("controller name 'pid' of package shadow-laws clashes with the one of package hydro_sync_nodes")
    for _ in range(2):
        with pytest.raises(ConfigError, match=message):
            reg.lookup('ftsmc')


def test_two_plugins_with_one_name_name_both(tmp_path, monkeypatch, plugin_site):
    plugin_site(tmp_path, 'laws-a', 'controllers', {'twin': 'laws_a:A'}, {'laws_a': LAW.format(cls='A', name='twin')})
    plugin_site(tmp_path, 'laws-b', 'controllers', {'twin': 'laws_b:B'}, {'laws_b': LAW.format(cls='B', name='twin')})
    monkeypatch.syspath_prepend(str(tmp_path))
    with pytest.raises(ConfigError, match="controller name 'twin' of package laws-b clashes with the one of package laws-a"):
        len(_registry())


def test_a_plugin_that_fails_to_import_is_named_and_the_others_work(tmp_path, monkeypatch, plugin_site):
    plugin_site(tmp_path, 'broken-laws', 'controllers', {'broken': 'broken_laws:Law'}, {'broken_laws': 'import no_such_module_here\n'})
    plugin_site(tmp_path, 'fine-laws', 'controllers', {'fine': 'fine_laws:Fine'}, {'fine_laws': LAW.format(cls='Fine', name='fine')})
    monkeypatch.syspath_prepend(str(tmp_path))
    seen: list[str] = []
    FAILURE_HOOKS.append(seen.append)
    try:
        reg = _registry()
        assert reg.lookup('fine').__name__ == 'Fine' and 'ftsmc' in reg
    finally:
        FAILURE_HOOKS.remove(seen.append)
    assert len(seen) == 1 and '\n' not in seen[0]
    assert seen[0].startswith('entry point broken = broken_laws:Law (group hydro_sync_nodes.controllers, '
                              'package broken-laws) failed to import: ModuleNotFoundError')
    with pytest.raises(ConfigError, match='entry point broken = broken_laws:Law'):
        reg.lookup('broken')


def test_an_entry_point_that_is_not_a_law_is_left_out(tmp_path, monkeypatch, plugin_site):
    plugin_site(tmp_path, 'odd-laws', 'controllers', {'odd': 'odd_laws:Law'}, {'odd_laws': 'class Law:\n    name = "odd"\n'})
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = _registry()
    assert 'odd' not in reg and 'is not a subclass of hydro_sync_nodes.core.controllers.Controller' in reg.failures['odd']


def test_register_refuses_a_second_class_under_a_builtin_name():
    from hydro_sync_nodes.core.controllers.pid import PidController

    class Impostor(PidController):
        name = 'pid'

    with pytest.raises(ConfigError, match="controller name 'pid' of package mine clashes with the one of package "
                                          "hydro_sync_nodes"):
        register(Impostor, 'mine')
    assert CONTROLLERS['pid'] is PidController


def test_unknown_names_get_a_suggestion():
    with pytest.raises(ConfigError, match=re.escape("unknown controller 'fmsmc' (did you mean 'ftsmc'?)")):
        CONTROLLERS.lookup('fmsmc')
