# my_circle.yaml
name: my_circle
contour: {type: circle, center: [0.2, 0.1], radius: 0.04, period_s: 1.0}
q0: reference
world:
  faults: [{type: BiasTorqueSpec, bias_nm: [2.0, 4.0], onset_s: 0.5}]
duration_s: 1.0
