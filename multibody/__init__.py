"""Independent Exudyn multibody model of the UAV (fuselage, struts, tyres as user force elements).

Every Exudyn name stays inside this package; the public facade is ``build_model`` and
``simulate``, which return data in the reduced model's body-frame convention.
"""
