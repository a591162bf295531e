<?xml version="1.0" ?>
<robot name="partnet_8002">
	<link name="base"/>
	<link name="link_0">
		<visual name="handle-1">
			<origin xyz="0 -0.6 0"/>
			<geometry>
				<mesh filename="textured_objs/original-4.obj"/>
			</geometry>
		</visual>
		<visual name="handle-2">
			<origin xyz="0 -0.6 0"/>
			<geometry>
				<mesh filename="textured_objs/original-5.obj"/>
			</geometry>
		</visual>
		<collision>
			<origin xyz="0 -0.6 0"/>
			<geometry>
				<mesh filename="textured_objs/original-4.obj"/>
			</geometry>
		</collision>
		<collision>
			<origin xyz="0 -0.6 0"/>
			<geometry>
				<mesh filename="textured_objs/original-5.obj"/>
			</geometry>
		</collision>
	</link>
	<joint name="joint_0" type="revolute">
		<origin xyz="0.0 0.6 0.0"/>
		<axis xyz="0 1 0"/>
		<child link="link_0"/>
		<parent link="link_1"/>
		<limit lower="-1.0471975511965976" upper="1.0471975511965976"/>
	</joint>
	<link name="link_1">
		<visual name="base-1">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-1.obj"/>
			</geometry>
		</visual>
		<visual name="base-2">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-2.obj"/>
			</geometry>
		</visual>
		<visual name="base-3">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-3.obj"/>
			</geometry>
		</visual>
		<collision>
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="cvx/base.obj"/>
			</geometry>
		</collision>
	</link>
	<link name="link_2">
		<visual name="stem-6">
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-6.obj"/>
			</geometry>
		</visual>
		<collision>
			<origin xyz="0 0 0"/>
			<geometry>
				<mesh filename="textured_objs/original-6.obj"/>
			</geometry>
		</collision>
	</link>
	<joint name="joint_2" type="prismatic">
		<origin xyz="0 0 0"/>
		<axis xyz="0 1 0"/>
		<child link="link_2"/>
		<parent link="link_1"/>
		<limit lower="0" upper="0.05"/>
	</joint>
	<joint name="joint_root" type="fixed">
		<origin xyz="0 0 0" rpy="1.570796326794897 0 -1.570796326794897"/>
		<child link="link_1"/>
		<parent link="base"/>
	</joint>
</robot>
