<!-- panda.xml: written by `python -m rbt_cli.mujoco.model` from pybullet_data's panda.urdf. -->
<mujoco model="panda">
  <compiler angle="radian"/>

  <asset>
    <mesh name="collision_link0" content_type="model/obj" file="meshes/collision/link0.obj"/>
    <mesh name="collision_link1" content_type="model/obj" file="meshes/collision/link1.obj"/>
    <mesh name="collision_link2" content_type="model/obj" file="meshes/collision/link2.obj"/>
    <mesh name="collision_link3" content_type="model/obj" file="meshes/collision/link3.obj"/>
    <mesh name="collision_link4" content_type="model/obj" file="meshes/collision/link4.obj"/>
    <mesh name="collision_link5" content_type="model/obj" file="meshes/collision/link5.obj"/>
    <mesh name="collision_link6" content_type="model/obj" file="meshes/collision/link6.obj"/>
    <mesh name="collision_link7" content_type="model/obj" file="meshes/collision/link7.obj"/>
    <mesh name="collision_hand" content_type="model/obj" file="meshes/collision/hand.obj"/>
    <mesh name="collision_finger" content_type="model/obj" file="meshes/collision/finger.obj"/>
  </asset>

  <worldbody>
    <body name="panda_link0" gravcomp="1">
      <inertial pos="0 0 0.05" mass="2.9" diaginertia="0.1 0.1 0.1"/>
      <geom pos="2.84495e-16 8.5652e-18 -5.55112e-16" quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link0"/>
      <body name="panda_link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0 -0.04 -0.05" mass="2.7" diaginertia="0.1 0.1 0.1"/>
        <joint name="panda_joint1" range="-2.9671 2.9671" actuatorfrcrange="-87 87" armature="0.1"/>
        <geom type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link1"/>
        <body name="panda_link2" quat="0.707107 -0.707107 0 0" gravcomp="1">
          <inertial pos="0 -0.04 0.06" mass="2.73" diaginertia="0.1 0.1 0.1"/>
          <joint name="panda_joint2" range="-1.8326 1.8326" actuatorfrcrange="-87 87" armature="0.1"/>
          <geom pos="5.0822e-20 2.77556e-16 -1.249e-16" quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link2"/>
          <body name="panda_link3" pos="0 -0.316 0" quat="0.707107 0.707107 0 0" gravcomp="1">
            <inertial pos="0.01 0.01 -0.05" mass="2.04" diaginertia="0.1 0.1 0.1"/>
            <joint name="panda_joint3" range="-2.9671 2.9671" actuatorfrcrange="-87 87" armature="0.1"/>
            <geom pos="-4.16334e-16 -2.32453e-16 3.53884e-16" quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link3"/>
            <body name="panda_link4" pos="0.0825 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
              <inertial pos="-0.03 0.03 0.02" mass="2.08" diaginertia="0.1 0.1 0.1"/>
              <joint name="panda_joint4" range="-3.1416 0" actuatorfrcrange="-87 87" armature="0.1"/>
              <geom quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link4"/>
              <body name="panda_link5" pos="-0.0825 0.384 0" quat="0.707107 -0.707107 0 0" gravcomp="1">
                <inertial pos="0 0.04 -0.12" mass="3" diaginertia="0.1 0.1 0.1"/>
                <joint name="panda_joint5" range="-2.9671 2.9671" actuatorfrcrange="-12 12" armature="0.1"/>
                <geom type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link5"/>
                <body name="panda_link6" quat="0.707107 0.707107 0 0" gravcomp="1">
                  <inertial pos="0.04 0 0" mass="1.3" diaginertia="0.1 0.1 0.1"/>
                  <joint name="panda_joint6" range="-0.0873 3.8223" actuatorfrcrange="-12 12" armature="0.1"/>
                  <geom pos="-4.85723e-16 -6.41848e-17 -7.97973e-17" quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link6"/>
                  <body name="panda_link7" pos="0.088 0 0" quat="0.707107 0.707107 0 0" gravcomp="1">
                    <inertial pos="0 0 0.08" mass="0.2" diaginertia="0.1 0.1 0.1"/>
                    <joint name="panda_joint7" range="-2.9671 2.9671" actuatorfrcrange="-12 12" armature="0.1"/>
                    <geom pos="-6.07153e-17 -5.89806e-17 -4.57967e-16" quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_link7"/>
                    <body name="panda_link8" pos="0 0 0.107" gravcomp="1">
                      <inertial pos="0 0 0" mass="0" diaginertia="0.1 0.1 0.1"/>
                      <body name="panda_hand" quat="0.92388 0 0 -0.382683" gravcomp="1">
                        <inertial pos="0 0 0.04" mass="0.81" diaginertia="0.1 0.1 0.1"/>
                        <geom quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_hand"/>
                        <body name="panda_leftfinger" pos="0 0 0.0584" gravcomp="1">
                          <inertial pos="0 0.01 0.02" mass="0.1" diaginertia="0.1 0.1 0.1"/>
                          <joint name="panda_finger_joint1" type="slide" range="0 0.04" actuatorfrcrange="-20 20" armature="0.01" axis="0 1 0"/>
                          <geom quat="1 0 0 0" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_finger"/>
                        </body>
                        <body name="panda_rightfinger" pos="0 0 0.0584" gravcomp="1">
                          <inertial pos="0 -0.01 0.02" mass="0.1" diaginertia="0.1 0.1 0.1"/>
                          <joint name="panda_finger_joint2" type="slide" range="0 0.04" actuatorfrcrange="-20 20" armature="0.01" axis="0 -1 0"/>
                          <geom quat="0 0 0 1" type="mesh" contype="2" rgba="1 1 1 1" mesh="collision_finger"/>
                        </body>
                        <body name="panda_grasptarget" pos="0 0 0.105" gravcomp="1">
                          <inertial pos="0 0 0" mass="0" diaginertia="0.1 0.1 0.1"/>
                        </body>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="panda_joint1" joint="panda_joint1" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="4500" biasprm="0 -4500 -134.164"/>
    <general name="panda_joint2" joint="panda_joint2" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="4500" biasprm="0 -4500 -134.164"/>
    <general name="panda_joint3" joint="panda_joint3" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="3500" biasprm="0 -3500 -118.322"/>
    <general name="panda_joint4" joint="panda_joint4" forcelimited="true" forcerange="-87 87" input="pos" biastype="affine" gainprm="3500" biasprm="0 -3500 -118.322"/>
    <general name="panda_joint5" joint="panda_joint5" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="2000" biasprm="0 -2000 -89.4427"/>
    <general name="panda_joint6" joint="panda_joint6" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="2000" biasprm="0 -2000 -89.4427"/>
    <general name="panda_joint7" joint="panda_joint7" forcelimited="true" forcerange="-12 12" input="pos" biastype="affine" gainprm="2000" biasprm="0 -2000 -89.4427"/>
    <general name="panda_finger_joint1" joint="panda_finger_joint1" forcelimited="true" forcerange="-20 20" input="pos" biastype="affine" gainprm="1000" biasprm="0 -1000 -40"/>
    <general name="panda_finger_joint2" joint="panda_finger_joint2" forcelimited="true" forcerange="-20 20" input="pos" biastype="affine" gainprm="1000" biasprm="0 -1000 -40"/>
  </actuator>
</mujoco>
