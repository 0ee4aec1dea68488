"""The three attacks that once broke a team for good, and the team healing from each: within
two periods of the attack stopping every running robot is alive in every other's view, under
its running incarnation, with the values it last sent; no phantom outlives the dead timeout;
one forged datagram puts nothing in anyone's beliefs (hil.bench.peer_attacks)."""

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
