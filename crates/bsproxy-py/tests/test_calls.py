"""Every call of the blocking API against the real daemon and its simulated robot."""

from __future__ import annotations

import math

import pytest

import bsproxy
from conftest import Daemon, eventually

BUS = "/dev/i2c-0"
LEFT, RIGHT, IMU, HAND, COMPASS, EEPROM = 0x10, 0x11, 0x71, 0x20, 0x1E, 0x50


def test_server_messages(robot: bsproxy.Client) -> None:
    v = robot.version()
    assert v.name == "bsproxy" and v.text.startswith("bsproxy ")
    assert str(v) == v.text and v.version.count(".") == 2
    assert "BrainPack foot" in robot.info() and "RCB-3 controller" in robot.info()
    rtt = robot.ping()
    assert isinstance(rtt, float) and 0 < rtt < 10
    assert robot.loopback(b"\x00hello\xff") == b"\x00hello\xff"
    assert robot.loopback(bytearray(252)) == bytes(252)
    assert robot.set_log_level("diag1") == 2
    assert robot.set_log_level(1) == 1
    assert robot.state == "connected" and robot.address.startswith("127.0.0.1:")


def test_feet(robot: bsproxy.Client) -> None:
    for address in (LEFT, RIGHT):
        with robot.foot(BUS, address) as foot:
            ids = foot.ids()
            assert (ids.device_id, ids.kind) == (0x4246, "BrainPack foot")
            raw = foot.raw()
            assert not raw.calibrated and len(raw) == 8 and list(raw) == list(raw.values)
            assert raw.total == sum(raw.values) and raw.sole + raw.toes == raw.values
            assert all(isinstance(v, int) and 0 <= v <= 255 for v in raw)
            assert raw[-1] == raw[7] and raw.total > 0
            foot.calibrate()
            zeroed = foot.calibrated()
            assert zeroed.calibrated and zeroed.total < raw.total
        assert foot.closed
    # A bus number is the bus, as i2cdetect takes it.
    assert robot.foot(0, LEFT).ids().device_id == 0x4246


def test_any_type_with_readings_by_its_key(robot: bsproxy.Client) -> None:
    # The daemon's list of types, not one of this package's: what a new type gets for nothing.
    assert bsproxy.sampled_types() == ["foot", "imu", "rcb3"]
    with robot.sampled("foot", BUS, LEFT) as foot:
        assert (foot.device, foot.reads) == ("foot", ["raw", "calibrated"])
        raw = foot.read("raw")
        assert len(raw) == 8 and all(isinstance(v, int) and 0 <= v <= 255 for v in raw)
        assert sum(raw) > 0 and len(foot.read("calibrated")) == 8
        with pytest.raises(ValueError, match='a foot reads raw or calibrated, not "positions"'):
            foot.read("positions")
    assert foot.closed
    imu = robot.sampled("imu", 0, IMU)
    assert abs(imu.read("raw")[2] - 192) <= 40, "about 1 g on z, the robot standing"
    positions = robot.sampled("rcb3", "/dev/ttyUSB0").read("positions")
    assert len(positions) == 24 and positions[0] == 16384
    with pytest.raises(ValueError, match="one of foot, imu, rcb3"):
        robot.sampled("hand", BUS, HAND)
    with pytest.raises(bsproxy.RequestRefusedError):
        robot.sampled("imu", BUS, LEFT)


def test_imu_reads_in_g(robot: bsproxy.Client) -> None:
    imu = robot.imu(BUS, IMU)
    assert imu.ids().kind == "BrainPack IMU"
    a = imu.raw()
    # At rest, flat: about 1 g down the z axis.
    assert abs(a.z - 1.0) < 0.25 and abs(a.x) < 0.25 and abs(a.y) < 0.25
    assert a.x == (a.raw[0] - 128) / 64
    imu.set_orientation(2)
    assert abs(imu.raw().x - 1.0) < 0.25
    imu.calibrate(2)
    c = imu.calibrated()
    assert c.calibrated and all(math.isfinite(v) for v in (c.x, c.y, c.z))
    imu.calibrate()


def test_hand_and_compass(robot: bsproxy.Client) -> None:
    assert robot.hand(BUS, HAND).ids().kind == "BrainPack hand"
    assert robot.compass(BUS, COMPASS).ids().kind == "BrainPack compass"


def test_rcb3(robot: bsproxy.Client) -> None:
    rcb3 = robot.rcb3("/dev/ttyUSB0")
    assert "RCB-3" in rcb3.version()
    positions = rcb3.positions()
    assert len(positions) == 24 and all(isinstance(p, float) for p in positions)
    limits = rcb3.limits()
    assert [l.servo for l in limits] == list(range(24))
    by_channel = {j.servo: j for j in bsproxy.KHR2_JOINTS}
    assert [l.joint for l in limits] == [by_channel[n].name if n in by_channel else None for n in range(24)]
    assert [l.ros_name for l in limits][10:15] == [
        "left_hip_roll", "left_hip_pitch", "left_knee", "left_ankle_pitch", "left_ankle_roll"]
    assert (limits[3].minimum, limits[3].maximum) == (-90.0, 90.0)
    # The left knee's servo is mounted reversed: it bends to negative degrees.
    assert (limits[12].minimum, limits[12].maximum) == (-130.0, 10.0)
    assert bsproxy.joint("left knee").servo == 12 and bsproxy.joint("left_knee").direction == -1
    with pytest.raises(ValueError, match='no servo "left leg"'):
        bsproxy.joint("left leg")
    with pytest.raises(ValueError, match='no servo "left leg"'):
        rcb3.move_servo("left leg", 1.0)
    rcb3.move_servo("right_elbow", 20.1, speed=127)
    eventually(lambda: rcb3.positions()[7] == 20.1, "the right elbow (7) at +20.1 deg, printed so")
    rcb3.move_servo(3, 20.0, speed=127)
    eventually(lambda: abs(rcb3.positions()[3] - 20.0) < 0.5, "servo 3 at +20 deg")
    rcb3.move_servo(3, -10)
    eventually(lambda: abs(rcb3.positions()[3] + 10.0) < 0.5, "servo 3 at -10 deg")
    rcb3.play(0)
    rcb3.stop()
    assert rcb3.keep_alive() is False  # no failsafe on this daemon


def test_raw_i2c(robot: bsproxy.Client) -> None:
    bus = robot.i2c(BUS)
    assert bus.scan() == (LEFT, RIGHT, COMPASS, HAND, 0x21, EEPROM, IMU)
    assert bus.write(EEPROM, b"\x10abc") == 4
    assert bus.transfer(EEPROM, b"\x10", 3) == b"abc"
    bus.write(EEPROM, b"\x10")
    assert bus.read(EEPROM, 3) == b"abc"
    assert isinstance(bus.read(EEPROM, 0), bytes)


def test_raw_serial_through_the_loopback_plug(robot: bsproxy.Client) -> None:
    with robot.serial("/dev/ttyS0") as port:
        port.configure(115200)
        port.configure(9600, data_bits=7, parity="E", stop_bits=2)
        port.configure(115200)
        assert port.transaction(b"hello", 5) == b"hello"
        assert port.write(b"xyz") == 3
        eventually(lambda: port.read(3) == b"xyz", "the written bytes come back")


def test_closed_things_say_so(robot: bsproxy.Client) -> None:
    foot = robot.foot(BUS, LEFT)
    foot.close()
    foot.close()
    assert "closed" in repr(foot)
    with pytest.raises(ValueError, match="foot at 0x10 on /dev/i2c-0 is closed"):
        foot.raw()
    robot.close()
    assert robot.state == "closed"
    with pytest.raises(bsproxy.LinkLostError, match="closed by this client"):
        robot.version()


def test_a_with_block_closes_the_connection(daemon: Daemon) -> None:
    with bsproxy.connect(daemon.address) as robot:
        foot = robot.foot(BUS, LEFT)
        assert foot.raw().total > 0
    assert robot.state == "closed"
    with pytest.raises(bsproxy.LinkLostError):
        foot.raw()
