"""Basilisk's ``inertialUKF`` (AVS Lab, ``pip install bsk``) run over recorded gyro and star-tracker arrays.

A benchmark-only peer. Its state is the MRP σ_BN and the body rate (no gyro bias); star-tracker
readings update it, and between them its output integrates the gyro buffer. Conventions, checked
on the data (the other sign integrates the gyro backwards: 38° off after 300 s without the
tracker): Basilisk's σ_BN is the MRP of [BN], the matrix that takes GCRF components to body
components, which is scipy's ``Rotation.inv().as_mrp()`` of our ``body_from_gcrf`` (scipy's
rotations are active, Basilisk's DCMs passive). Its star-tracker noise is the MRP covariance,
1/16 of the rotation-vector covariance for small errors (σ ≈ θ/4).

Each step of the simulation is one gyro epoch: the gyro sample goes in one packet of the
buffer, time-tagged half a step early (Basilisk integrates each packet's rate from the previous
packet's time to its own), and a tracker reading, when there is one, is written at the epoch.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.spatial.transform import Rotation


def _mrp_bn(body_from_gcrf_xyzw: np.ndarray) -> np.ndarray:
    return Rotation.from_quat(body_from_gcrf_xyzw).inv().as_mrp()


def run_inertial_ukf(
    t_ns: np.ndarray,
    gyro: np.ndarray,
    star: np.ndarray,
    star_cov: np.ndarray,
    *,
    q_sigma: float,
    q_rate: float,
) -> tuple[np.ndarray, float]:
    """``body_from_gcrf`` (N, 4) estimated by ``inertialUKF``, and the wall time, s.

    Args:
        t_ns: Epochs, int64 ns, uniform.
        gyro: Rates, rad/s (N, 3).
        star: Measured ``body_from_gcrf`` (N, 4), NaN rows without a reading; row 0 has one.
        star_cov: Its rotation-vector covariance in body axes, rad² (3, 3).
        q_sigma, q_rate: Process noise of the MRP and rate states (the UKF's ``qNoise``).
    """
    from Basilisk.architecture import messaging
    from Basilisk.fswAlgorithms import inertialUKF
    from Basilisk.utilities import SimulationBaseClass

    t = t_ns - t_ns[0]
    dt_ns = int(t[1] - t[0])
    sim = SimulationBaseClass.SimBaseClass()
    sim.CreateNewProcess('bench').addTask(sim.CreateNewTask('ukf', dt_ns))
    ukf = inertialUKF.inertialUKF()
    ukf.ModelTag = 'inertialUKF'
    sim.AddModelToTask('ukf', ukf)
    ukf.alpha, ukf.beta, ukf.kappa, ukf.switchMag = 0.02, 2.0, 0.0, 1.2
    tracker = inertialUKF.STMessage()
    tracker.noise = (np.asarray(star_cov) / 16.0).reshape(9).tolist()
    ukf.STDatasStruct.STMessages = [tracker]
    ukf.STDatasStruct.numST = 1
    ukf.stateInit = [*_mrp_bn(star[0]), *gyro[0]]
    ukf.covarInit = np.diag([1e-4] * 3 + [1e-6] * 3).reshape(36).tolist()
    ukf.qNoise = np.diag([q_sigma] * 3 + [q_rate] * 3).reshape(36).tolist()
    low_pass = inertialUKF.LowPassFilterData()
    low_pass.hStep = dt_ns * 1e-9
    low_pass.omegCutoff = 15.0 / (2 * np.pi)
    ukf.gyroFilt = [low_pass, low_pass, low_pass]
    ukf.maxTimeJump = 10
    vehicle = messaging.VehicleConfigMsgPayload()
    vehicle.ISCPntB_B = [900.0, 0.0, 0.0, 0.0, 800.0, 0.0, 0.0, 0.0, 600.0]
    wheels = messaging.RWArrayConfigMsgPayload()
    wheels.numRW = 0
    inputs = (
        messaging.VehicleConfigMsg().write(vehicle), messaging.RWArrayConfigMsg().write(wheels),
        messaging.RWSpeedMsg().write(messaging.RWSpeedMsgPayload()),
    )  # fmt: skip
    gyro_msg, star_msg = messaging.AccDataMsg(), messaging.STAttMsg()
    ukf.STDatasStruct.STMessages[0].stInMsg.subscribeTo(star_msg)
    ukf.massPropsInMsg.subscribeTo(inputs[0])
    ukf.rwParamsInMsg.subscribeTo(inputs[1])
    ukf.rwSpeedsInMsg.subscribeTo(inputs[2])
    ukf.gyrBuffInMsg.subscribeTo(gyro_msg)
    record = ukf.navStateOutMsg.recorder()
    sim.AddModelToTask('ukf', record)
    sim.InitializeSimulation()
    have = np.all(np.isfinite(star), axis=1)
    start = time.perf_counter()
    for k in range(len(t)):
        now = int(t[k])
        packet = messaging.AccPktDataMsgPayload()
        packet.measTime = max(now - dt_ns // 2, 0)
        packet.gyro_B = [float(x) for x in gyro[k]]
        buffer = messaging.AccDataMsgPayload()
        buffer.accPkts = [packet]
        gyro_msg.write(buffer, now)
        if have[k]:
            reading = messaging.STAttMsgPayload()
            reading.timeTag = now
            reading.MRP_BdyInrtl = [float(x) for x in _mrp_bn(star[k])]
            star_msg.write(reading, now)
        sim.ConfigureStopTime(now)
        sim.ExecuteSimulation()
    elapsed = time.perf_counter() - start
    sigma = np.asarray(record.sigma_BN)[-len(t) :]
    return Rotation.from_mrp(sigma).inv().as_quat(), elapsed


__all__ = ['run_inertial_ukf']
