"""Sampling and hold between the 0.1 s plant and the controllers (do-mpc's loop glue).

Shape of the loop (the plant never imports the controller; this module sits
downstream of both)::

    plant (0.1 s)  --Measurement-->  MpcAdapter  --meas, preview-->  Controller (cffi)
          ^                                 |
          +------- PlantCommand (ZOH, Ts) <-+

:class:`MpcAdapter` is called at every plant step (so its estimator can
average the sensors) and asks the controller for a command every control
period ``Ts_s`` (the problem's), holding it in between.  The controller sees
only what a vehicle ECU would: T_evap, W_bl, T_cab, T_amb, cabin RH (the
anti-fog humidity sensor of automatic climate control; used only for the
T̄_evap bound), vehicle speed and its preview, its own COP estimate, and the
P_DACP,targ preview.  The names are the field table's all along: the plant's
``Measurement.T_evap_C`` is the controller's ``T_evap_C`` is the log's.
Commands to the plant: ``T_evap_targ_C`` as returned; blower command
``W_bl_kgps + dW_bl_kgps`` with the measured flow (eq. 2).
"""

import math

import numpy as np

from pcs.design import fields as F
from pcs.design.moisture import load_moisture
from pcs.design.status import SENSOR_CHECKS, STATUS_BY_NAME, sensor_bit
from pcs.hil.comfort import glass_temperature_C
from pcs.hil.estimator import CoilBias, CopEstimator, DacpBias, MoistureSource
from pcs.hil.faults import FaultInjector
from pcs.hil.log import ControlLog
from pcs.hil.preview import HumidityPolicy, PreviewBuilder, dew_point_C
from pcs.plant.benchmark import BenchmarkController
from pcs.plant.params import DEFAULT_PARAMS
from pcs.plant.plant import PlantCommand

__all__ = ["MpcAdapter", "BenchmarkAdapter"]

#: What the plant's sensors give directly (COP: the estimator's; the economic mode's fields: :mod:`pcs.hil.eco`).
#: The bits of ``sensor_fault`` that hold the W_bl reading implausible.
_W_BL_BITS = sum(sensor_bit("W_BL", k) for k, _ in SENSOR_CHECKS)
_SENSED = tuple(f.name for f in F.of_role(F.MEASUREMENT) if f.name != "COP" and f.neutral is None)


class MpcAdapter:
    """Turns plant measurements into the controller's measurement and preview; holds its command.

    Parameters
    ----------
    controller : pcs.bindings.controller.Controller
        The PCS controller (any backend); its ``problem`` gives N and Ts.
    p_targ_3s_W : numpy.ndarray
        P_DACP,targ at t = 0, Ts, 2 Ts, ..., W.
    beta_map : BetaMap or None
        None: β = 1.
    humidity : HumidityPolicy
        The T̄_evap bound from the cabin humidity limit.
    degradation : PreviewDegradation
    plant_dt_s : float
        Plant step, s.
    bias_gain : float
        Gain of the DACP model-error filter.
    faults : FaultInjector, optional
        Fault injection on the controller's side (sensors, preview, optimiser).
    solar_Wm2 : float
        The sun-load sensor's irradiance (the windscreen estimate of the fog limit), W/m2.
    moisture : pcs.design.moisture.MoistureModel, optional
        Default: the identified preset.
    eco : pcs.hil.eco.EcoInputs, optional
        The economic mode's inputs (``pcs-eco``): cabin estimate, humidity, speed preview, comfort ceiling.
    """

    def __init__(self, controller, p_targ_3s_W, beta_map=None, humidity=None, degradation=None,
                 plant_dt_s=DEFAULT_PARAMS.dt_s, bias_gain=0.5, faults=None, solar_Wm2=0.0, moisture=None,
                 eco=None):
        problem = controller.problem
        self.ctrl = controller
        self.N = problem.N
        self.Ts_s = problem.Ts_s
        self.stride = int(round(self.Ts_s / plant_dt_s))
        self.previews = PreviewBuilder(p_targ_3s_W, problem, self.stride, beta_map, degradation)
        self.humidity = humidity or HumidityPolicy()
        self.moisture = moisture or load_moisture()
        self.source = MoistureSource(self.moisture, self.Ts_s)
        self.solar_Wm2 = float(solar_Wm2)
        self.envelope = None
        self.coil_bias = CoilBias()
        self.cop = CopEstimator()
        self.bias = DacpBias(controller.calib["gamma"], controller.calib["c_p_J_kgK"], bias_gain)
        self.faults = faults or FaultInjector(Ts_s=self.Ts_s)
        self.log = ControlLog()
        self.eco = eco
        self.calls = 0
        self.k = 0
        self.cmd = None

    def step(self, m, pv):
        """Plant-rate call: accumulate the estimator's window; every Ts ask the controller, else hold."""
        first = self.calls == 0
        self.calls += 1
        if not first:
            self.cop.add(m)
            if self.eco is not None:
                self.eco.add(m)
        if not first and (self.calls - 1) % self.stride != 0:
            return self.cmd
        cop = self.cop.update()
        k = self.k
        self.k += 1
        t_s = k * self.Ts_s
        m = self.faults.measurement(m, t_s, k)  # what the controller's sensors report
        speeds = self.previews.speeds(pv)
        beta = self.previews.beta(speeds)
        bias = self.bias.update(m)
        T_dew = dew_point_C(m.T_cab_C, m.RH_cab) if math.isfinite(m.T_cab_C) else math.nan
        G = self.source.update(m)
        T_glass = float(glass_temperature_C(m.T_cab_C, m.T_amb_C, m.speed_kmh, self.solar_Wm2))
        base = self.humidity.base_C(self.moisture, m.T_cab_C, m.RH_cab, G, m.W_bl_kgps, T_glass)
        self.envelope = self.humidity.envelope_C(self.envelope, base, m.T_evap_C)
        bound = self.humidity.preview(base, self.envelope, self.N)
        tighten = self.coil_bias.update(m.T_evap_C)
        preview = self.previews.preview(k, beta, bias, np.maximum(bound - tighten, self.humidity.T_lo_C))
        meas = {name: getattr(m, name) for name in _SENSED}
        meas["COP"] = cop
        if self.eco is not None:
            meas.update(self.eco.update(m, G, None if self.cmd is None else self.cmd.T_evap_targ_C))
            preview["speed_preview_kmh"] = speeds
            preview["SET_max_C"] = self.eco.ceiling(k, self.N)
            preview["T_coil_econ_C"] = self.eco.coil_target(self.N)
        self.faults.before_step(self.ctrl, t_s)
        res = self.ctrl.step(meas, self.faults.preview(preview, t_s))
        pred = getattr(res, "T_evap_pred_C", None)
        status = getattr(res, "status", STATUS_BY_NAME["OK"])
        # predictions are written only for valid inputs (0 otherwise), and a reading the controller holds
        # implausible is not one to learn the coil model's error from
        self.coil_bias.predicted(pred[1] if pred is not None else None,
                                 valid=status not in (STATUS_BY_NAME["BAD_MEASUREMENT"], STATUS_BY_NAME["BAD_PREVIEW"],
                                                      STATUS_BY_NAME["IMPLAUSIBLE_MEASUREMENT"]))
        # the blower set-point: the flow the controller used plus its move (its substitute for the reading
        # when the plausibility monitor holds the W_bl sensor implausible; else the reading itself)
        w_used = m.W_bl_kgps
        if getattr(res, "sensor_fault", 0) & _W_BL_BITS and res.W_bl_pred_kgps[0] > 0.0:
            w_used = float(res.W_bl_pred_kgps[0])
        w_cmd = w_used + res.dW_bl_kgps
        # the fan duty request (pcs-eco with edf_request = 1); 0 leaves the vehicle's own fan map
        u_req = float(getattr(res, "u_fan_req", 0.0))
        self.cmd = PlantCommand(res.T_evap_targ_C, w_cmd, u_req if u_req > 0.0 else None)
        self.log.record(t_s, meas=meas, preview=preview, result=res, W_bl_cmd_kgps=w_cmd, T_dew_cab_C=T_dew,
                        speed_kmh=speeds[0], speed_preview_kmh=speeds, DACP_bias_W=bias,
                        P_targ_bench_W=self.previews.target(k)[0], moisture_source_kgps=G,
                        T_evap_max_humidity_C=base, T_evap_bound_1_C=bound[1], coil_bias_K=tighten,
                        T_glass_C=T_glass)
        return self.cmd


class BenchmarkAdapter:
    """The benchmark ATC (plant-rate) with its commands logged every control period.

    The log holds the plant's measurement (its own COP), the command's
    ``T_evap_targ_C`` and ``W_bl_cmd_kgps``, and the speed.
    """

    def __init__(self, Ts_s, plant_dt_s=DEFAULT_PARAMS.dt_s):
        self.inner = BenchmarkController()
        self.Ts_s = Ts_s
        self.stride = int(round(Ts_s / plant_dt_s))
        self.calls = 0
        self.log = ControlLog()

    def step(self, m, pv):
        cmd = self.inner.step(m, pv)
        if self.calls % self.stride == 0:
            self.log.record(self.calls // self.stride * self.Ts_s,
                            meas={name: getattr(m, name) for name in F.names(F.MEASUREMENT) if hasattr(m, name)},
                            result=cmd, W_bl_cmd_kgps=cmd.W_bl_cmd_kgps,
                            speed_kmh=pv.speed_kmh[0] if len(pv.speed_kmh) else 0.0)
        self.calls += 1
        return cmd
