"""What a subscription's liveliness events say of a topic's publishers (core alone)."""

from vessel_control.core.safety.liveliness import PeerLiveliness


def test_the_last_live_publisher_killed_is_lost_once_and_a_new_one_is_back():
    peer = PeerLiveliness("/odom", "odometry publisher", 0.5)
    said = peer.update(1, 0, 1, 0)                              # matched: alive
    assert said == ("alive", "watching the odometry publisher on /odom (liveliness lease "
                             "0.5 s)")
    change, text = peer.update(0, 1, -1, 1)                     # killed: not alive
    assert change == "lost" and peer.lost and peer.losses == 1
    assert text == ("the odometry publisher on /odom is gone (no sign of it for its "
                    "liveliness lease of 0.5 s)")
    assert peer.update(0, 0, 0, -1) is None                     # its match removed later
    assert peer.update(1, 0, 1, 0) == ("back", "/odom has a live odometry publisher again")
    assert not peer.lost


def test_a_publisher_that_leaves_is_lost_and_one_of_two_is_not():
    peer = PeerLiveliness("/cmd_wrench", "commander", 0.5)
    peer.update(1, 0, 1, 0)
    assert peer.update(2, 0, 1, 0) is None
    assert peer.update(1, 1, -1, 1) is None                     # one of two killed
    change, text = peer.update(0, 1, -1, 0)                     # the other stopped
    assert change == "lost" and text.endswith("(it left the topic)")
    assert peer.update(0, 0, 0, -1) is None


def test_a_loss_is_a_loss_even_when_its_coming_alive_was_added_up_with_it():
    peer = PeerLiveliness("/cmd_wrench", "commander", 0.5)
    peer.update(1, 0, 1, 0)
    assert peer.update(0, 1, -1, 1)[0] == "lost"
    # A new commander came alive and was killed between two events taken: one event.
    assert peer.update(0, 2, 0, 1)[0] == "lost" and peer.losses == 2
