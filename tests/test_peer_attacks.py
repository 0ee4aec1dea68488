"""The attacks that once broke a team for good, and the team healing from each: within two
periods of the attack stopping every running robot is alive in every other's view, under its
running incarnation, with the values it last sent; no phantom outlives the attack by two
periods; no running robot is declared dead; one forged datagram puts nothing in anyone's
beliefs (hil.bench.peer_attacks)."""

from __future__ import annotations

import pytest

from hil.bench.peer_attacks import AttackConfig, run_attack


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_replayed_old_incarnation_is_never_adopted_over_the_live_one(seed: int) -> None:
    out = run_attack(AttackConfig("replay", seed=seed))
    assert out["team_key"]  # a key does not stop a replay: freshness does
    assert out["heal_s"] <= 2.0 and out["healthy_at_end"]
    # robot 4 never heard robot 1's reboot: it takes the replay until the real one speaks
    assert out["phantom_s"] <= 2.0
    assert out["drops"]["old_incarnation"] > 0


@pytest.mark.parametrize("seed", [0, 1])
def test_one_forged_incarnation_from_a_key_holder_changes_no_belief(seed: int) -> None:
    out = run_attack(AttackConfig("forge", seed=seed, forge_count=1))
    assert out["forged_values_believed"] == 0 and out["phantom_s"] == 0.0
    assert out["membership_changes_seen"] == 0  # nobody was ejected, nobody rejoined
    assert out["heal_s"] == 0.0


def test_a_key_holder_who_keeps_sending_is_believed_only_while_it_does() -> None:
    out = run_attack(AttackConfig("forge", forge_count=0, attack_s=5.0))
    assert out["forged_values_believed"] > 0  # the key authenticates the team, not the robot
    assert out["phantom_s"] <= 5.0 + 0.1
    assert out["heal_s"] <= 2.0 and out["healthy_at_end"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bit_flipped_copies_without_a_key_are_dropped_by_the_crc(seed: int) -> None:
    out = run_attack(AttackConfig("bitflip", seed=seed))
    assert not out["team_key"]
    assert out["phantom_s"] == 0.0 and out["membership_changes_seen"] == 0
    assert out["heal_s"] == 0.0 and out["forged_values_believed"] == 0
    assert out["drops"]["bad_crc"] > 100  # counted, never believed
    assert all(out["targets"].values())


@pytest.mark.parametrize("seed", [0, 1])
def test_one_max_sequence_datagram_locks_no_robot_out(seed: int) -> None:
    """Version 2 as it landed took it, and every real datagram after it was stale: robot 2
    was declared dead 10 s later and stayed dead while it kept sending."""
    out = run_attack(AttackConfig("seq-jump", seed=seed))
    assert not out["team_key"]  # anyone can send it to a keyless team
    assert out["running_declared_dead"] == 0 and out["forged_values_believed"] == 0
    assert out["heal_s"] == 0.0 and out["healthy_at_end"]
    assert all(out["targets"].values())


def test_a_stream_of_sequence_jumps_is_believed_only_while_it_keeps_talking() -> None:
    """Jumped numbers one a period are a line that keeps talking: believed while it does
    (without a key it is a robot as good as the real one), forgotten when it stops."""
    out = run_attack(AttackConfig("seq-jump", forge_count=0, attack_s=5.0))
    assert out["forged_values_believed"] > 0 and out["running_declared_dead"] == 0
    assert out["heal_s"] == 0.0 and out["phantom_after_stop_s"] == 0.0


@pytest.mark.parametrize("seed", [0, 1])
def test_a_spoofed_console_loses_its_slot_at_the_real_consoles_next_datagram(seed: int) -> None:
    """A keyless spoofer under the console's own incarnation, always a number ahead: it is
    believed while it sends (nothing tells it apart), the real console is never declared
    dead, and holds its slot again within two periods of the spoofer's last datagram."""
    out = run_attack(AttackConfig("console-spoof", seed=seed))
    assert out["forged_values_believed"] > 0
    assert out["running_declared_dead"] == 0
    assert out["heal_s"] <= 2.0 and out["phantom_after_stop_s"] <= 2.0
    assert all(out["targets"].values())


@pytest.mark.parametrize("seed", [0, 1])
def test_an_old_life_is_not_taken_back_by_replay_after_its_successor_crashed(seed: int) -> None:
    """Version 2 as it landed took robot 1's first life back once its second was silent for
    two periods: a phantom for 10.4 s."""
    out = run_attack(AttackConfig("old-life", seed=seed))
    assert out["team_key"]
    assert out["phantom_s"] == 0.0 and out["drops"]["old_incarnation"] > 0
    assert all(out["targets"].values())


def test_a_key_holder_who_stops_is_forgotten_at_the_robots_next_datagram() -> None:
    out = run_attack(AttackConfig("forge", forge_count=0, attack_s=5.0))
    assert out["heal_s"] <= 1.0 and out["phantom_after_stop_s"] <= 1.0
