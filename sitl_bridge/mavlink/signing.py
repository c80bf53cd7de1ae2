"""MAVLink 2 signing and the GCS allow-list on the bridge's links, as ArduPilot's GCS_Signing.

With a key configured every link signs what it sends and accepts only frames signed with the
key whose timestamp is newer than the last one from the same (link id, system, component)
stream. Unsigned frames are refused except RADIO_STATUS and RADIO, which radios inject
unsigned (ArduPilot's and MAVProxy's accept lists). pymavlink consults its
`allow_unsigned_callback` for bad signatures as well as for unsigned frames (SPEC §13), so the
callback here refuses every frame whose signature failed: a wrong key is never let through by
the accept list. Refused frames are counted by reason: unsigned, wrong key, replayed (right
key, timestamp not newer).

SETUP_SIGNING addressed to the autopilot installs a new key on every link (ArduPilot keeps one
key for all channels) and writes it to the key file; with signing active it only passes when
signed with the current key. An all-zero key removes signing.

The allow-list (ArduPilot has none; PX4 and ArduPilot both honour SYSID_MYGCS only for the
failsafe) refuses commands, mode changes, mission writes and parameter writes from systems not
listed, with the protocol's answer: COMMAND_ACK DENIED, MISSION_ACK DENIED; other writes are
dropped. Components of the vehicle's own system (the companion) always pass.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mav

from companion.clock import Clock
from companion.security import SigningKey, SigningKeyError, signature_matches, write_key_file

__all__ = ["GuardCounts", "LinkGuard", "SigningConfig"]

log = logging.getLogger(__name__)

_UNSIGNED_ALLOWED = frozenset({mav.MAVLINK_MSG_ID_RADIO_STATUS, mav.MAVLINK_MSG_ID_RADIO})
_COMMANDS = frozenset({"COMMAND_LONG", "COMMAND_INT"})
_MISSION_WRITES = frozenset(
    {
        "MISSION_COUNT",
        "MISSION_CLEAR_ALL",
        "MISSION_ITEM",
        "MISSION_ITEM_INT",
        "MISSION_SET_CURRENT",
    }
)
_OTHER_WRITES = frozenset(
    {
        "SET_MODE",
        "PARAM_SET",
        "RC_CHANNELS_OVERRIDE",
        "SET_POSITION_TARGET_GLOBAL_INT",
        "SET_POSITION_TARGET_LOCAL_NED",
        "MANUAL_CONTROL",
        "SETUP_SIGNING",
    }
)


@dataclass(frozen=True)
class SigningConfig:
    """What the bridge was started with: a key (None: signing off until SETUP_SIGNING), the key
    file new keys are saved to, and the ground-station systems allowed to command (None: any)."""

    key: SigningKey | None = None
    key_file: Path | None = None
    gcs_system_ids: frozenset[int] | None = None


@dataclass
class GuardCounts:
    """Frames refused on one link, by reason, and the signed frames accepted."""

    signed_ok: int = 0
    unsigned_refused: int = 0
    wrong_key_refused: int = 0
    replay_refused: int = 0
    not_allowed_refused: int = 0
    keys_installed: int = 0

    @property
    def refused(self) -> int:
        return (
            self.unsigned_refused
            + self.wrong_key_refused
            + self.replay_refused
            + self.not_allowed_refused
        )


@dataclass
class _LinkState:
    name: str
    conn: Any  # pymavlink mavfile
    link_id: int
    counts: GuardCounts = field(default_factory=GuardCounts)
    sig_failed: bool = False  # set by the signature check, read by the unsigned callback


class LinkGuard:
    """Signing and the allow-list for a set of links sharing one key."""

    def __init__(self, config: SigningConfig, own_system: int, clock: Clock) -> None:
        self.config = config
        self.own_system = own_system
        self._clock = clock
        self._base: tuple[int, float] | None = None  # (timestamp, clock time) it was taken at
        key = config.key
        self._key: SigningKey | None = key if key is not None and not key.disabled else None
        self._links: dict[str, _LinkState] = {}

    @property
    def signing(self) -> bool:
        return self._key is not None

    def attach(self, name: str, conn: Any) -> None:
        """Guard the pymavlink connection of link `name` (link ids number the links)."""
        state = _LinkState(name, conn, link_id=len(self._links))
        self._links[name] = state
        self._apply(state)

    def counts(self, name: str) -> GuardCounts:
        return self._links[name].counts

    def totals(self) -> GuardCounts:
        out = GuardCounts()
        for state in self._links.values():
            for f in vars(out):
                setattr(out, f, getattr(out, f) + getattr(state.counts, f))
        return out

    # --- signing on the pymavlink parser -------------------------------------------------------

    def _apply(self, state: _LinkState) -> None:
        mavobj = state.conn.mav
        if self._key is None:
            state.conn.disable_signing()
            return
        previous = mavobj.signing.timestamp
        # pymavlink picks the wall-clock timestamp when none is given; a saved later one wins,
        # so our timestamps never go backwards (MAVLink signing: "monotonically increasing").
        state.conn.setup_signing(
            self._key.key,
            sign_outgoing=True,
            allow_unsigned_callback=lambda m, msg_id: self._allow_unsigned(state, msg_id),
            link_id=state.link_id,
        )
        mavobj.signing.timestamp = max(mavobj.signing.timestamp, previous, self._key.timestamp_10us)
        if self._base is None:
            self._base = (mavobj.signing.timestamp, self._clock.now_s())
        check = type(mavobj).check_signature

        def checked(msgbuf: bytearray, src_system: int, src_component: int) -> bool:
            ok = bool(check(mavobj, msgbuf, src_system, src_component))
            if ok:
                state.counts.signed_ok += 1
            else:
                state.sig_failed = True
                key = self._key.key if self._key is not None else b""
                if signature_matches(key, bytes(msgbuf)):
                    state.counts.replay_refused += 1
                    self._note(state, "replayed (old timestamp)", src_system, src_component)
                else:
                    state.counts.wrong_key_refused += 1
                    self._note(state, "signed with another key", src_system, src_component)
            return ok

        mavobj.check_signature = checked

    def _allow_unsigned(self, state: _LinkState, msg_id: int) -> bool:
        if state.sig_failed:
            state.sig_failed = False
            return False  # a bad signature never passes on the accept list
        if msg_id in _UNSIGNED_ALLOWED:
            return True
        state.counts.unsigned_refused += 1
        self._note(state, f"unsigned (message id {msg_id})", None, None)
        return False

    def _note(self, state: _LinkState, what: str, system: int | None, comp: int | None) -> None:
        who = "" if system is None else f" from {system}/{comp}"
        log.debug("%s link: refused a frame%s: %s", state.name, who, what)
        if state.counts.refused in (1, 10, 100, 1000, 10000):
            log.warning("%s link: %d frames refused (%s)", state.name, state.counts.refused, what)

    def refresh(self) -> None:
        """Keep the outgoing timestamp at least the time elapsed since signing began: pymavlink
        only adds 1 per packet, and a ground station refuses a new stream more than a minute
        behind its own clock (ArduPilot likewise advances it from its clock)."""
        if self._base is None or self._key is None:
            return
        stamp0, t0_s = self._base
        now = stamp0 + int((self._clock.now_s() - t0_s) * 100_000)
        for state in self._links.values():
            signing = state.conn.mav.signing
            signing.timestamp = max(signing.timestamp, now)

    # --- messages that passed the parser -------------------------------------------------------

    def admit(self, name: str, msg: Any) -> tuple[bool, list[Any]]:
        """Whether `msg`, parsed on link `name`, goes on to the autopilot and router, and the
        replies the guard itself sends back on that link."""
        state = self._links[name]
        kind = msg.get_type()
        source = msg.get_srcSystem()
        allowed = self.config.gcs_system_ids
        writes = kind in _COMMANDS or kind in _MISSION_WRITES or kind in _OTHER_WRITES
        if allowed is not None and writes and source != self.own_system and source not in allowed:
            state.counts.not_allowed_refused += 1
            self._note(state, f"{kind} from a system not on the GCS allow-list", source, None)
            return False, _denial(msg)
        if kind == "SETUP_SIGNING":
            if msg.target_system in (0, self.own_system):
                self._setup(msg, state)
            return False, []
        return True, []

    def _setup(self, msg: Any, state: _LinkState) -> None:
        try:
            key = SigningKey(bytes(msg.secret_key), int(msg.initial_timestamp))
        except SigningKeyError as exc:
            log.warning("%s link: SETUP_SIGNING refused: %s", state.name, exc)
            return
        if self.config.key_file is not None and not key.disabled:
            # Saved before it is used: whoever sees the link signed finds the key on disk too.
            try:
                write_key_file(self.config.key_file, key)
            except SigningKeyError as exc:
                log.warning("%s link: key not saved (used until restart): %s", state.name, exc)
        self._key = None if key.disabled else key
        state.counts.keys_installed += 1
        log.warning(
            "%s link: signing %s by %d/%d",
            state.name,
            "removed" if key.disabled else "key installed",
            msg.get_srcSystem(),
            msg.get_srcComponent(),
        )
        for each in self._links.values():
            self._apply(each)

    def save(self) -> None:
        """Store the latest timestamp sent with the key (on shutdown), so it never repeats."""
        if self._key is None or self.config.key_file is None:
            return
        stamp = max(s.conn.mav.signing.timestamp for s in self._links.values())
        write_key_file(self.config.key_file, SigningKey(self._key.key, stamp))


def _denial(msg: Any) -> list[Any]:
    kind = msg.get_type()
    src, comp = msg.get_srcSystem(), msg.get_srcComponent()
    if kind in _COMMANDS:
        denied = mav.MAV_RESULT_DENIED
        return [mav.MAVLink_command_ack_message(msg.command, denied, 0, 0, src, comp)]
    if kind in _MISSION_WRITES and kind != "MISSION_SET_CURRENT":
        mission_type = getattr(msg, "mission_type", 0)
        return [mav.MAVLink_mission_ack_message(src, comp, mav.MAV_MISSION_DENIED, mission_type)]
    return []
